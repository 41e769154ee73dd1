"""Test helper: a copy of a built .ssp with one value of one parameter set edited."""
import zipfile

from lxml import etree

from cosim.system.ssd import NS


def edit_parameter_set(ssp, folder, ssv_name, parameter, value, edited, unit=None, rename=None):
    """Extract ``ssp`` into ``folder``, set ``parameter`` of ``resources/<ssv_name>`` to
    ``value`` (a Real; with ``unit`` as its unit attribute; under the name ``rename``)
    and archive the folder as ``edited``; returns (the value it had, the edited .ssv
    file in ``folder``)."""
    with zipfile.ZipFile(ssp) as archive:
        archive.extractall(folder)
    ssv = folder / "resources" / ssv_name
    tree = etree.parse(str(ssv))
    (node,) = tree.getroot().findall(f"ssv:Parameters/ssv:Parameter[@name='{parameter}']/ssv:Real", NS)
    previous = node.get("value")
    node.set("value", repr(float(value)))
    if unit is not None:
        node.set("unit", unit)
    if rename is not None:
        node.getparent().set("name", rename)
    tree.write(str(ssv), xml_declaration=True, encoding="UTF-8")
    with zipfile.ZipFile(edited, "w") as archive:
        for file in sorted(folder.rglob("*")):
            if file.is_file():
                archive.write(file, file.relative_to(folder).as_posix())
    return previous, ssv
