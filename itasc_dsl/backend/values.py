"""The values part of a controller: its table of tunable values and its build id.

A controller's gains, targets, band bounds and limits (front/tunable.py) are the table
``<name>_tunable[NT]`` that the data and bounds functions read, defined with
``<name>_build_id()`` in a translation unit of its own (the part ``values``). Everything
else of the build does not depend on those values, so a recompile after changing only
them regenerates this part's text, the sources' build id and the manifest, compiles
this part alone and links it with the objects of the previous build (backend/retune.py).

:func:`finish` makes the final ``<name>.c``, ``<name>.h``, manifest and the values part
from the :class:`Templates` that emit.py leaves (the texts with the table and the build
id still open) and the table's values: emit.py ends with it, and so does a recompile
from the cache, so both give the same bytes.

Standard library only (PyYAML for the templates, which a cold build makes): a recompile
from the cache imports neither CasADi nor PyYAML.
"""

from __future__ import annotations

import copy
import hashlib
from dataclasses import dataclass

__all__ = ["Templates", "Finished", "finish", "declaration", "num", "array", "yaml_text",
           "manifest_template", "yaml_float",
           "BUILD_ID_PENDING", "VALUES_PENDING"]

# stands for the build id until it is known (it hashes the text it is written into)
BUILD_ID_PENDING = "@@build-id@@"
# stands for the values section in <name>.c until the values are known
VALUES_PENDING = "@@tunable-values@@\n"

_HIDDEN = ("#if defined(__GNUC__)\n__attribute__((visibility(\"hidden\")))\n#endif\n")


def num(x: float) -> str:
    """A double as C source: the shortest round-trip form, always with '.' or 'e'."""
    x = float(x)
    if x != x or x in (float("inf"), float("-inf")):
        raise ValueError(f"non-finite constant {x} in generated tables")
    s = repr(x)
    return s if ("." in s or "e" in s) else s + ".0"


def array(values, fmt=str, per_line: int = 8) -> str:
    """A C initialiser ``{...}``, ``per_line`` values a line (``{0}`` when empty)."""
    vals = [fmt(v) for v in values]
    if not vals:
        return "{0}"
    lines = [", ".join(vals[i : i + per_line]) for i in range(0, len(vals), per_line)]
    return "{\n    " + ",\n    ".join(lines) + "\n}"


def yaml_text(d: dict) -> str:
    """The manifest's YAML (stable key order)."""
    import yaml  # here: a retune (finish) does not need it

    return yaml.safe_dump(d, sort_keys=False, default_flow_style=False, width=100,
                          allow_unicode=True)


def declaration(P: str, U: str, nt: int) -> str:
    """The table's declaration, for the entry points' tables (empty without one)."""
    if not nt:
        return ""
    return (f"/* the tunable values (gains, targets, band bounds, limits): the values part */\n"
            f"{_HIDDEN}extern const double {P}tunable[{U}_NT];\n")


def _section(P: str, U: str, values: tuple[float, ...]) -> str:
    out = ("/* ---- the values part: tunable values and the build id (a recompile after a "
           "change of\n * gains, targets, band bounds or limits compiles only this) ---- */\n")
    if values:
        out += f"{_HIDDEN}const double {P}tunable[{len(values)}] = {array(values, num)};\n"
    return out + f"const char *{P}build_id(void) {{ return {U}_BUILD_ID; }}\n"


@dataclass(frozen=True)
class Templates:
    """A controller's texts before its values and build id are filled in (emit.py)."""

    name: str
    c_source: str  # with VALUES_PENDING and BUILD_ID_PENDING
    header: str  # with BUILD_ID_PENDING
    manifest: str  # YAML without build_id, with a marker for each tunable limit
    id_head: str  # the build id before its hash: name-abiA-nqN-npN-nyN-
    part_head: str  # the first line of every part
    nt: int


@dataclass(frozen=True)
class Finished:
    c_source: str
    header: str
    manifest: str
    values_part: str  # the values part's text (includes <name>.h)
    build_id: str


def _marker(k: int) -> str:
    return f"@@itasc-tunable-{k}@@"


def manifest_template(d: dict, velocity: tuple[tuple[int, int], ...], limit_gain: int) -> str:
    """The manifest ``d`` (a dict without build id) as YAML with a marker where a tunable
    value shows: the velocity limit of joint j in extra.joint_limits (``velocity``:
    (joint, table index)), extra.limit_gain (table index ``limit_gain``, -1: none)."""
    d = copy.deepcopy(d)
    for joint, k in velocity:
        d["extra"]["joint_limits"][joint]["velocity"] = _marker(k)
    if limit_gain >= 0:
        d["extra"]["limit_gain"] = _marker(limit_gain)
    return yaml_text(d)


def yaml_float(x: float) -> str:
    """A finite float as PyYAML's safe dumper writes it (SafeRepresenter.represent_float):
    ``repr`` in lower case, '.0' before an exponent without a '.'."""
    value = repr(float(x)).lower()
    if "." not in value and "e" in value:
        value = value.replace("e", ".0e", 1)
    return value


def _manifest(tpl: Templates, values: tuple[float, ...]) -> str:
    """The manifest's YAML without its build id, the tunable values filled in."""
    text = tpl.manifest
    for k, v in enumerate(values):
        text = text.replace(f"'{_marker(k)}'", yaml_float(v)) if _marker(k) in text else text
    return text


def _with_build_id(text: str, build_id: str) -> str:
    """The manifest's YAML ``text`` with ``build_id: ...`` right after the top-level
    ``abi_version`` it belongs with: the line that dumping the dict with that key there
    writes (a plain scalar of letters, digits, '_' and '-'), inserted instead of dumping
    again."""
    at = text.index("\nabi_version: ") + 1
    at = text.index("\n", at) + 1
    return text[:at] + f"build_id: {build_id}\n" + text[at:]


def finish(tpl: Templates, values: tuple[float, ...]) -> Finished:
    """The final texts of a controller with the table ``values`` (NT,)."""
    if len(values) != tpl.nt:
        raise ValueError(f"{tpl.name}: {len(values)} tunable values for a table of {tpl.nt}")
    P, U = tpl.name + "_", tpl.name.upper()
    section = _section(P, U, tuple(values))
    c_source = tpl.c_source.replace(VALUES_PENDING, section)
    # The build id names these exact sources: a hash of the C, the header and the manifest
    # as they are without it, so that the runtime can tell a library that does not belong
    # to the manifest beside it (an interrupted rebuild) from one that does.
    text = _manifest(tpl, values)
    digest = hashlib.sha256("\0".join((c_source, tpl.header, text)).encode())
    build_id = tpl.id_head + digest.hexdigest()[:16]
    part = (tpl.part_head + f'#include "{tpl.name}.h"\n#define ITASC_PART 5\n' + section)
    return Finished(c_source.replace(BUILD_ID_PENDING, build_id),
                    tpl.header.replace(BUILD_ID_PENDING, build_id),
                    _with_build_id(text, build_id),
                    part.replace(BUILD_ID_PENDING, build_id), build_id)
