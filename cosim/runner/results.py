"""What a run produced and what it was: :class:`RunResult`, and the provenance read
off a loaded system (the variants its FMUs are, their checksums, the units recorded)."""
from __future__ import annotations  # the field types stay text: numpy is imported where it is used

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Dict, Optional

if TYPE_CHECKING:
    import numpy as np

from ..catalog import DEFAULT_VARIANTS, VARIANTS
from ..scenario.definition import Scenario
from ..system.ssd import fmu_digest


@dataclass
class RunResult:
    """What a run produced and what it was: recorded results, metric values (and
    why any is NaN), files written, and the provenance the manifest records."""
    scenario: Scenario
    results: np.ndarray
    metrics: Dict[str, float] = field(default_factory=dict)
    files: Dict[str, Path] = field(default_factory=dict)
    error: Optional[str] = None
    write_error: Optional[str] = None   # which file could not be written in the output folder, and why
    warnings: list = field(default_factory=list)
    metric_notes: Dict[str, str] = field(default_factory=dict)
    variants: Dict[str, str] = field(default_factory=dict)       # block -> variant (or FMU file)
    overrides: Dict[str, dict] = field(default_factory=dict)     # key -> {value, unit, source}
    units: Dict[str, str] = field(default_factory=dict)          # recorded column -> unit
    descriptions: Dict[str, str] = field(default_factory=dict)   # recorded column -> what it is
    fmus: Dict[str, dict] = field(default_factory=dict)          # component -> {file, sha256, fmi_version}
    build: Dict[str, object] = field(default_factory=dict)       # the .ssp given, or the build cache's word
    started: str = ""
    wall_time_s: float = 0.0

    def label(self, column):
        """``north position (m)``: what a recorded column is and its unit, for an axis;
        the column's name when its FMU does not describe it."""
        unit = self.units.get(column) or "1"
        described = self.descriptions.get(column, "").split(" (")[0].split(";")[0].strip()
        return f"{described or column} ({unit})"

    @property
    def chosen_variants(self):
        """{block: variant} of the blocks not on their default variant."""
        return {b: v for b, v in self.variants.items() if DEFAULT_VARIANTS.get(b) != v}

    @property
    def variants_label(self):
        return " ".join(f"{b}={v}" for b, v in self.chosen_variants.items()) or "default"

    @property
    def fmi3_components(self):
        """The components whose FMUs are FMI 3.0 (the others are FMI 2.0)."""
        return [c for c, fmu in self.fmus.items() if fmu.get("fmi_version", "").startswith("3.")]

    @property
    def fmi_label(self):
        """"FMI 2.0", "FMI 3.0", or "FMI 3.0: fins; 2.0: the others" for a mixed system."""
        fmi3 = self.fmi3_components
        if not fmi3 or len(fmi3) == len(self.fmus):
            return "FMI 3.0" if fmi3 else "FMI 2.0"
        return f"FMI 3.0: {', '.join(fmi3)}; 2.0: the others"


def recorded_units(system, variables):
    """{column: unit} of the recorded ``(component, variable)`` pairs that declare one, and time."""
    units = {"time": "s"}
    for component, name in variables:
        declared = system.components[component].variables.get(name)
        if declared is not None and declared.unit:
            units[f"{component}.{name}"] = declared.unit
    return units


def recorded_descriptions(system, variables):
    """{column: description} of the recorded ``(component, variable)`` pairs that have one."""
    described = {"time": "time"}
    for component, name in variables:
        declared = system.components[component].variables.get(name)
        if declared is not None and getattr(declared, "description", None):
            described[f"{component}.{name}"] = declared.description
    return described


def variants_of(system):
    """{block: variant name} of a loaded system, from its FMUs' model identifiers and
    file names (ours are ``<identifier>.fmu``); a user's FMU by its file name, even a
    copy of one of ours under another name (``--use sensors=my_imu.fmu``)."""
    chosen = {}
    for name, component in system.components.items():
        identifier = component.model_description.coSimulation.modelIdentifier
        file_name = Path(component.fmu_path).name
        known = [variant for variant, recipe in VARIANTS.get(name, {}).items()
                 if recipe.identifier == identifier and file_name == f"{identifier}.fmu"]
        chosen[name] = known[0] if known else file_name
    return chosen


def fmu_checksums(system):
    """{component: {file, sha256, fmi_version}}, hashed once per loaded system."""
    cached = getattr(system, "_fmu_checksums", None)
    if cached is None:
        cached = {name: {"file": Path(c.fmu_path).name, "sha256": fmu_digest(c),
                         "fmi_version": c.model_description.fmiVersion}
                  for name, c in system.components.items()}
        system._fmu_checksums = cached
    return cached
