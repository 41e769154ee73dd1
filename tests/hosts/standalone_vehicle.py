"""Child-process host for tests/test_fmus.py: the vehicle FMU simulated by fmpy alone, with the
project's packages (fmus, cosim) made unimportable, so that the FMU can carry nothing of them.

Usage: standalone_vehicle.py REPOSITORY FMU; prints RESULT t_end z psi."""
import importlib.abc
import os
import sys

BLOCKED = {"fmus", "cosim"}


class Blocker(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in BLOCKED:
            raise ImportError(f"{name} is not available in this test")
        return None


sys.meta_path.insert(0, Blocker())
repo = os.path.realpath(sys.argv[1])
# drop the source tree from the path, but keep site-packages (CI's venv lives inside the
# repository); the blocker above refuses the project's packages wherever they are installed
sys.path[:] = [p for p in sys.path if p not in ("", ".") and
               ("site-packages" in p or not os.path.realpath(p).startswith(repo))]
for name in BLOCKED:
    try:
        __import__(name)
    except ImportError:
        pass
    else:
        raise SystemExit(f"{name} is importable")

from fmpy import simulate_fmu  # noqa: E402  (imported only once the blocker is in place)

result = simulate_fmu(sys.argv[2], stop_time=1.0, output_interval=0.01,
                      start_values={"fin_Z": 0.684, "fin_N": 0.1}, output=["z", "psi"])
leaked = sorted(m for m in sys.modules if m.partition(".")[0] in BLOCKED)
assert not leaked, leaked
print("RESULT", repr(float(result["time"][-1])), repr(float(result["z"][-1])), repr(float(result["psi"][-1])))
