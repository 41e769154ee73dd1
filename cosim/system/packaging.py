"""The .ssp: the system's FMUs built for a choice of variants, packaged with the SSD and
the parameter sets (SSP 1.0: ``SystemStructure.ssd``, ``resources/*.fmu``,
``resources/<set>_<component>.ssv``)."""
import shutil
import tempfile
from pathlib import Path

from ..catalog import PARAMETER_SETS, parse_fmi, parse_use
from ..files import files_in_place, refuse_link
from ..fmu.archive import write_archive
from ..fmu.build import build_fmus
from ..fmu.portable import PYTHON_CHOICES
from .interface import check_choice
from .ssd import NS, SSD_TEMPLATE, SSP_NAME, parse_ssd
from .ssv import ssv_file_name, write_ssv


def build(out_dir, use=None, fmi=None, python=PYTHON_CHOICES[0]):
    """Build the FMUs and the system's .ssp into ``out_dir``; returns the .ssp path.

    use  {block: variant name or .fmu path} or ["block=variant", ...]; None: the
         default variant of every block (``uuv-cosim list`` shows them).
    fmi  the FMI version of the FMUs built: 2 (None: the default) or 3, or
         {block: version} (or ["fins=3", ...]) for a system of both.
    python  "bundled" (the default): each FMU carries this CPython and runs on a
         machine with no Python; "system": it uses a Python on that machine.
    Raises VariantError listing every interface mismatch of a chosen FMU.
    """
    out_dir = Path(out_dir)
    choices = parse_use(use)
    versions = parse_fmi(fmi)
    recipes = [c.recipe for c in choices.values() if c.recipe is not None]
    refuse_link(out_dir / "fmus")  # the FMUs would land wherever it points, outside out_dir
    built = build_fmus(out_dir / "fmus", recipes, fmi=versions, python=python)
    template = parse_ssd(SSD_TEMPLATE)
    components = {}
    for block, choice in choices.items():
        fmu_path = built[block] if choice.recipe is not None else choice.fmu
        check_choice(template.components[block], choice, Path(fmu_path))
        specs = choice.recipe.specs() if choice.recipe is not None else None
        components[block] = (fmu_path, specs)
    return package(out_dir, components)


def package(out_dir, components, ssd=SSD_TEMPLATE):
    """Write ``out_dir/gen2_uuv.ssp``: the SSD, resources/*.fmu and resources/<set>_<component>.ssv.

    ``components`` maps each SSD component to ``(fmu_path, specs)``: its FMU
    and the parameter specs its parameter sets are written from (None for a
    user's FMU, which then runs on its own start values, unbound). Only the
    components' sources and bindings change; the topology is the SSD's.
    """
    from lxml import etree
    out_dir = Path(out_dir)
    tree = etree.parse(str(ssd))
    with tempfile.TemporaryDirectory(prefix="uuv_cosim_package_") as tmp:
        return _package(out_dir, components, tree, Path(tmp))


def _package(out_dir, components, tree, staging):
    (staging / "resources").mkdir(parents=True)
    for node in tree.getroot().findall("ssd:System/ssd:Elements/ssd:Component", NS):
        name = node.get("name")
        fmu_path, specs = components[name]
        node.set("source", f"resources/{Path(fmu_path).name}")
        shutil.copy2(fmu_path, staging / "resources" / Path(fmu_path).name)
        if specs is None:
            for bindings in node.findall("ssd:ParameterBindings", NS):
                node.remove(bindings)
            continue
        for set_name in PARAMETER_SETS:
            values = {parameter: spec.values[set_name] for parameter, spec in specs.items()}
            file_name = ssv_file_name(set_name, name)
            write_ssv(staging / "resources" / file_name, Path(file_name).stem, values, specs)
    tree.write(str(staging / "SystemStructure.ssd"), xml_declaration=True, encoding="UTF-8")
    archive_path = out_dir / SSP_NAME
    with files_in_place({"ssp": archive_path}) as (hidden, _):  # written aside, renamed when complete
        write_archive(hidden["ssp"], {str(file.relative_to(staging)): file.read_bytes()
                                      for file in staging.rglob("*") if file.is_file()})
    return archive_path
