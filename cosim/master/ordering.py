"""The stepping order: algebraic loops refused, the Gauss-Seidel order derived.

Both read the SSD's connections and what each component declares of its outputs'
direct dependencies on its inputs (``slaves[name].dependencies``: {output: [input
names], or None for "every input", the FMI default}), so they serve any set of
slaves that declare them: the FMUs' (:mod:`cosim.master.slaves`) or the block
slaves run in-process by :mod:`cosim.reports.pure_loop`.
"""
from ..errors import AlgebraicLoopError


def _depends(slave, output, input_name):
    deps = slave.dependencies.get(output, [])
    return deps is None or input_name in deps  # None: depends on every input (FMI default)


def check_algebraic_loops(system, slaves):
    """Raise AlgebraicLoopError naming the variables of a feedthrough cycle."""
    graph = {}
    for c in system.connections:
        graph.setdefault((c.start_element, c.start_connector), set()).add((c.end_element, c.end_connector))
    connected_outputs = {}
    for c in system.connections:
        connected_outputs.setdefault(c.start_element, set()).add(c.start_connector)
    for c in system.connections:
        slave = slaves[c.end_element]
        for output in connected_outputs.get(c.end_element, ()):
            if _depends(slave, output, c.end_connector):
                graph.setdefault((c.end_element, c.end_connector), set()).add((c.end_element, output))
    state, stack = {}, []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt):] + [nxt]
                raise AlgebraicLoopError("algebraic loop (direct feedthrough all around): "
                                         + " -> ".join(f"{a}.{b}" for a, b in cycle))
            if state.get(nxt) is None:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if state.get(node) is None:
            visit(node)


def gauss_seidel_order(system, slaves):
    """Component stepping order for Gauss-Seidel.

    A connection A.y -> B.u is *strong* when B's outputs depend directly on u
    and A.y is itself computed from A's connected inputs (not a state): then B
    must step after A. Strong edges are added first, then the others, each
    set in the SSD's connection order and only as long as it closes no
    cycle; the first that would is the one-step delay of the loop. Two strong
    edges can oppose each other without an algebraic loop between variables
    (fins.X -> vehicle feeds through to the accelerations, and vehicle.u_r,
    which depends on the current the environment feeds it, -> fins.U): the
    earlier connection wins. Ties keep the SSD's component order.
    """
    names = list(system.components)
    connected_inputs = {}
    for c in system.connections:
        connected_inputs.setdefault(c.end_element, set()).add(c.end_connector)
    edges = set()

    def strong(c):
        source, target = slaves[c.start_element], slaves[c.end_element]
        feeds_through = any(_depends(target, o, c.end_connector) for o in target.dependencies)
        source_deps = source.dependencies.get(c.start_connector, [])
        from_inputs = source_deps is None or bool(set(source_deps) & connected_inputs.get(c.start_element, set()))
        return feeds_through and from_inputs

    def reaches(a, b):
        seen, todo = set(), [a]
        while todo:
            n = todo.pop()
            if n == b:
                return True
            if n not in seen:
                seen.add(n)
                todo.extend(t for s, t in edges if s == n)
        return False

    for c in system.connections:
        a, b = c.start_element, c.end_element
        if a != b and strong(c) and not reaches(b, a):
            edges.add((a, b))
    for c in system.connections:
        a, b = c.start_element, c.end_element
        if a != b and (a, b) not in edges and not reaches(b, a):
            edges.add((a, b))
    order, remaining = [], list(names)
    while remaining:
        ready = [n for n in remaining if not any(t == n and s in remaining for s, t in edges)]
        if not ready:  # a guard: every edge was added only if it closed no cycle
            raise AlgebraicLoopError("components " + ", ".join(remaining) + " form a feedthrough cycle")
        order.append(ready[0])
        remaining.remove(ready[0])
    return order
