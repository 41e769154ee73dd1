"""Reading what a user writes: TOML files, built-in names, typed values, times.

Every reader takes ``where`` (the file and key, or the flag, the value came
from) and refuses a wrong value with one line that names it; the error class
is the caller's (a scenario's problems are :class:`ScenarioError`, a sweep
spec's :class:`SweepError`).
"""
import math
import os
import tomllib
import zipfile
from pathlib import Path

from .errors import ScenarioError, did_you_mean


def display_name(name):
    """A file name (a str or Path) as text that prints and plots whatever its bytes:
    bytes that are not UTF-8 (held by Python as surrogate escapes) shown as \\xNN."""
    return os.fsencode(os.fspath(name)).decode("utf-8", "backslashreplace")


def builtin_names(folder):
    """The built-in files' names (stems) in ``folder``, sorted."""
    return sorted(p.stem for p in Path(folder).glob("*.toml"))


def resolve(name_or_path, folder, what="scenario", error=ScenarioError):
    """A built-in name (a .toml file in ``folder``) or a path to a .toml file."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        return path
    builtin = Path(folder) / f"{name_or_path}.toml"
    if builtin.is_file():
        return builtin
    names = builtin_names(folder)
    raise error(f"no {what} {str(name_or_path)!r}{did_you_mean(name_or_path, names)}: "
                "not a file, and the built-ins are " + ", ".join(names))


def read_toml(path, what="scenario", error=ScenarioError):
    """(data, text) of a TOML file; ``error`` naming the file for a file that cannot be
    read, is binary (an .ssp or .fmu given by mistake), is not UTF-8 or not TOML."""
    try:
        with open(path, "rb") as file:
            raw = file.read()
    except OSError as failure:
        raise error(f"{path}: cannot read: {failure.strerror or failure}") from None
    if zipfile.is_zipfile(path) or b"\0" in raw[:4096]:
        hint = {".ssp": f"did you mean `uuv-cosim run SCENARIO --ssp {path}`?",
                ".fmu": f"did you mean `--use BLOCK={path}`?"}.get(Path(path).suffix.lower(),
                                                                  f"a {what} is a TOML text file")
        raise error(f"{path}: not a {what} file (a binary file); {hint}")
    try:
        text = raw.decode("utf-8")
        return tomllib.loads(text), text
    except UnicodeDecodeError as failure:
        raise error(f"{path}: not a {what} file (not UTF-8 text: {failure.reason} "
                    f"at byte {failure.start})") from None
    except tomllib.TOMLDecodeError as failure:
        raise error(f"{path}: not valid TOML: {failure}") from None


def check_times(stop_time, step_size, record_interval=1, names=("stop_time", "step_size", "record interval"),
                where=""):
    """Refuse a stop time or step that is not finite and > 0, a stop time that is
    not a whole number of steps, or a record interval that is not a whole number
    >= 1. ``names`` are what the caller calls them (scenario keys, CLI flags)."""
    prefix = f"{where}: " if where else ""
    for name, value in zip(names[:2], (stop_time, step_size)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise ScenarioError(f"{prefix}{name}{' ' if name.startswith('--') else ' = '}{value!r}: "
                                "must be a finite number of seconds > 0")
    steps = stop_time / step_size
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
        raise ScenarioError(f"{prefix}{names[0]}{' ' if names[0].startswith('--') else ' = '}{stop_time:g} s "
                            f"is not a whole number of communication steps of {step_size:g} s ({names[1]})")
    if isinstance(record_interval, bool) or not isinstance(record_interval, int) or record_interval < 1:
        raise ScenarioError(f"{prefix}{names[2]} = {record_interval!r}: must be a whole number >= 1")


def variable_name(where, target):
    """``"component.variable"`` -> [component, variable]."""
    if not isinstance(target, str) or target.count(".") != 1 or not all(target.split(".")):
        raise ScenarioError(f"{where}: {target!r} must be 'component.variable'")
    return target.split(".")


def refuse_unknown_keys(where, table, allowed, error=ScenarioError):
    extra = sorted(set(table) - allowed)
    if extra:
        hints = "".join(did_you_mean(e, allowed) for e in extra[:1])
        raise error(f"{where}: unknown key(s) {', '.join(extra)}{hints}; allowed: {', '.join(sorted(allowed))}")


def table(where, value):
    if not isinstance(value, dict):
        raise ScenarioError(f"{where}: must be a table, not {type(value).__name__} {value!r}")
    return value


def list_of_tables(where, value):
    if not isinstance(value, list) or not all(isinstance(entry, dict) for entry in value):
        raise ScenarioError(f"{where}: must be an array of tables ([[...]] entries)")
    return value


def text(where, value):
    if not isinstance(value, str):
        raise ScenarioError(f"{where}: {value!r} is not a string")
    return value


def number(where, value):
    """A finite number, as a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where}: {value!r} is not a number")
    if not math.isfinite(value):
        raise ScenarioError(f"{where}: {value!r} is not finite")
    return float(value)


def whole_number(where, value, minimum, error=ScenarioError):
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise error(f"{where}: {value!r} must be a whole number >= {minimum}")
    return value


def start_value(where, value):
    """A start value: a finite number, a Boolean or a string."""
    if isinstance(value, (bool, str)):
        return value
    return number(where, value)


def window(where, value):
    """[t_start, t_end] in s with t_start < t_end."""
    if (not isinstance(value, list) or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in value)
            or value[0] >= value[1]):
        raise ScenarioError(f"{where}: {value!r} must be [t_start, t_end] in s with t_start < t_end")
    return [float(v) for v in value]


def assignment(text_, flag="--set"):
    """``component.variable=value`` -> (key, value): a number, true/false, or text."""
    if not isinstance(text_, str) or "=" not in text_:
        raise ScenarioError(f"{flag} {text_!r}: expected component.variable=value")
    key, value = text_.split("=", 1)
    key = key.strip()
    variable_name(f"{flag} {text_!r}", key)
    try:
        parsed = float(value)
    except ValueError:  # true/false for Booleans, else text for String parameters
        word = value.strip().lower()
        parsed = (word == "true") if word in ("true", "false") else value
    else:
        if not math.isfinite(parsed):
            raise ScenarioError(f"{flag} {text_!r}: {value.strip()} is not a finite number")
    return key, parsed
