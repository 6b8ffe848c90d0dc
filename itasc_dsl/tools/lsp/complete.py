"""Completion: what may come next at the cursor, from the tokens before it.

The text being typed rarely parses, so the context is read from the tolerant lexer's
tokens: the block the cursor is in (``robot``/``synergy``/``limits``/``phase`` or the top
level), the statement it is in (from its leading keyword), and the tokens of that
statement before the cursor. Names come from the declarations in the text as it is now
(a token scan, :func:`declarations`) and from the robot models of the last check
(joints, groups, sites, links: ``index.PART_KINDS``). After a number, a vector or a
parenthesised expression the units are offered, those of the expected dimension first.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .document import Snapshot
from .index import FUNCTIONS, PART_KINDS
from .lexer import Token, code_tokens
from .units import UNIT_WORDS, Dims, unit


@dataclass(frozen=True)
class Entry:
    """One completion: ``kind`` is the word for what it is (``keyword``, ``joint``, ...);
    ``glued`` entries go right after the token before the cursor (a unit after a
    number: nothing the editor could filter by)."""

    label: str
    kind: str
    detail: str = ""
    rank: int = 5  # lower sorts first
    glued: bool = False


TOP = ("task", "flag", "const", "param", "robot", "scene", "object", "frame", "chain",
       "index", "synergy", "output", "constraint", "limits", "phase", "avoid", "clearance")
BLOCK_STATEMENTS = {
    "robot": ("group", "initial", "weight", "base", "control"),
    "synergy": ("column", "offset"),
    "limits": ("position", "velocity", "gain"),
    "phase": ("activate", "next"),
}
_DECLARING = ("task", "flag", "const", "param", "robot", "object", "frame", "chain", "index",
              "synergy", "output", "constraint", "phase", "group", "clearance")
CONSTRAINT_OPTIONS = ("gain", "priority", "weight", "damping", "if")
AVOID_OPTIONS = ("margin", "allowance", "activation", "gain", "if", "except")
INDEX_OPTIONS = ("of", "in", "along", "using", "weights", "damping")
CHAIN_TYPES = ("cartesian", "cylindrical", "spherical", "custom")
MOTIONS = ("tx", "ty", "tz", "rx", "ry", "rz")

_LENGTH, _ANGLE, _TIME, _RATE = (1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, -1)


@dataclass
class Declared:
    """Names the text declares now, by kind (from a token scan, so also while it does
    not parse); ``groups`` maps a group to its robot, ``chains`` a chain to its type and
    listed coordinates."""

    names: dict[str, list[str]] = field(default_factory=dict)
    groups: dict[str, str] = field(default_factory=dict)
    chains: dict[str, tuple[str, list[str]]] = field(default_factory=dict)

    def of(self, *kinds: str) -> list[str]:
        out: list[str] = []
        for k in kinds:
            out.extend(n for n in self.names.get(k, ()) if n not in out)
        return out


def declarations(tokens: list[Token]) -> Declared:
    """Every ``KEYWORD NAME`` that declares a name, with the block structure."""
    d = Declared()
    blocks: list[tuple[str, str]] = []  # (opening keyword, its name)
    stmt: list[Token] = []
    for t in tokens:
        if t.text == "{" and t.kind == "op":
            head = stmt[0].text if stmt else ""
            blocks.append((head, stmt[1].text if len(stmt) > 1 else ""))
            stmt = []
            continue
        if t.text == "}" and t.kind == "op":
            if blocks:
                blocks.pop()
            stmt = []
            continue
        block = blocks[-1][0] if blocks else ""
        starts = BLOCK_STATEMENTS.get(block, TOP)
        if t.kind == "keyword" and t.text in starts:
            stmt = [t]
        else:
            stmt.append(t)
        if len(stmt) != 2 or stmt[1].kind != "name":
            if stmt and stmt[0].text == "chain":
                _chain_tokens(d, stmt)
            continue
        head, name = stmt[0].text, stmt[1].text
        if block == "robot" and head == "group":
            d.names.setdefault("group", []).append(name)
            d.groups[name] = blocks[-1][1]
        elif not block and head in TOP and head not in ("task", "scene", "limits"):
            d.names.setdefault(head, []).append(name)
    return d


def _chain_tokens(d: Declared, stmt: list[Token]) -> None:
    # chain NAME : TYPE A -> B ( c1 , c2 ... )
    if len(stmt) < 4 or stmt[1].kind != "name":
        return
    ctype = stmt[3].text if stmt[2].text == ":" else ""
    coords: list[str] = []
    if "(" in [t.text for t in stmt]:
        inside = stmt[[t.text for t in stmt].index("(") + 1:]
        groups: list[list[str]] = [[]]
        for t in inside:
            if t.text == ",":
                groups.append([])
            elif t.kind == "name":
                groups[-1].append(t.text)
        coords = [g[-1] for g in groups if g]
    d.chains[stmt[1].text] = (ctype, coords)


@dataclass(frozen=True)
class _Context:
    block: str  # "" at the top level
    block_name: str  # the robot of a robot block, ...
    stmt: list[Token]  # the statement's tokens before the cursor (its keyword first)
    glued_to: Token | None  # the token the cursor touches, when not a word being typed


def _context(tokens: list[Token], line: int, column: int) -> _Context:
    before: list[Token] = []
    touching: Token | None = None
    for t in tokens:
        if (t.line, t.end) > (line, column) and (t.line, t.column) >= (line, column):
            break
        if (t.line, t.column) < (line, column) <= (t.line, t.end):
            # the cursor is inside or at the end of this token: a word being typed
            if t.kind in ("name", "keyword", "unit"):
                break
            touching = t if (t.line, t.end) == (line, column) else None
        before.append(t)
    blocks: list[tuple[str, str]] = []
    stmt: list[Token] = []
    for t in before:
        if t.kind == "op" and t.text == "{":
            blocks.append((stmt[0].text if stmt else "", stmt[1].text if len(stmt) > 1
                           else ""))
            stmt = []
        elif t.kind == "op" and t.text == "}":
            if blocks:
                blocks.pop()
            stmt = []
        else:
            block = blocks[-1][0] if blocks else ""
            if t.kind == "keyword" and t.text in BLOCK_STATEMENTS.get(block, TOP):
                stmt = [t]
            else:
                stmt.append(t)
    block, name = blocks[-1] if blocks else ("", "")
    return _Context(block, name, stmt, touching)


def complete(snap: Snapshot, line: int, column: int) -> list[Entry]:
    """Completions at a 1-based point, best first."""
    tokens = code_tokens(list(snap.tokens))
    ctx = _context(tokens, line, column)
    d = declarations(tokens)
    out = _Completer(snap, d, ctx).run()
    seen: set[str] = set()
    unique = []
    for e in sorted(out, key=lambda e: (e.rank, e.label)):
        if e.label not in seen:
            seen.add(e.label)
            unique.append(e)
    return unique


class _Sources:
    """The kinds of names a position may take, each appended to ``out``."""

    def __init__(self, snap: Snapshot, declared: Declared, ctx: _Context) -> None:
        self.snap = snap
        self.d = declared
        self.ctx = ctx
        self.out: list[Entry] = []

    def words(self, words: tuple[str, ...] | list[str], kind: str = "keyword", rank: int = 5,
              detail: str = "") -> None:
        self.out.extend(Entry(w, kind, detail, rank) for w in words)

    def names(self, *kinds: str, rank: int = 3) -> None:
        for k in kinds:
            self.words(self.d.of(k), k, rank, k)

    def model_names(self, attr: str, kind: str, robot: str | None = None) -> None:
        """Names of one part kind (``joint_names``, ``site_names``, ...) of one robot or
        of every robot of the last check."""
        for name, model in self.snap.models.items():
            if model is None or (robot is not None and name != robot):
                continue
            self.words(list(getattr(model, attr, ())), kind, 2, f"{kind} of {name}")

    def joints(self, robot: str | None = None, groups: bool = True) -> None:
        self.model_names("joint_names", "joint", robot)
        if groups:
            for g in self.d.of("group"):
                if robot is None or self.d.groups.get(g) == robot:
                    self.words([g], "group", 3, f"group of {self.d.groups.get(g, '?')}")

    def expression(self) -> None:
        self.names("const", "param")
        self.words(["pi"], "builtin", 4)
        self.words(list(FUNCTIONS), "function", 6)

    def refs(self, synergies: bool = False) -> None:
        self.words([c + "." for c in self.d.of("chain")], "chain", 2, "chain")
        self.names("index", "output")
        if synergies:
            self.names("synergy")
        self.words(["q."], "builtin", 4, "joint positions")

    def frames(self, world: bool = True) -> None:
        self.names("frame", rank=2)
        if world:
            self.words(["world"], "builtin", 3)

    def units(self, expected: Dims | None) -> None:
        glued = self.ctx.glued_to is not None
        for w in UNIT_WORDS:
            scale, dims = unit(w)
            rank = 4
            if expected is not None and dims == expected:
                rank = 0 if scale == 1.0 else 1  # the SI unit first
            self.out.append(Entry(w, "unit", _unit_detail(w), rank, glued))



class _CollisionStatements(_Sources):
    """`avoid` and `clearance` (docs/collision.md): the shape sets they name and the
    options of `avoid`."""

    def shape_sets(self) -> None:
        """What an `avoid` or `clearance` list may name (docs/collision.md, "Names"):
        groups, robots, objects, the robots' links, `world`; shapes by name are in the
        scene and not offered."""
        for g in self.d.of("group"):
            self.words([g], "group", 2, f"group of {self.d.groups.get(g, '?')}")
        self.names("robot", "object", rank=2)
        self.model_names("link_names", "link")
        self.words(["world"], "builtin", 3, "every scene shape not on a robot")

    def s_avoid(self, rest: list[Token]) -> None:
        texts = [t.text for t in rest]
        last = texts[-1] if texts else None
        if "except" in texts and last in ("in", ","):
            self.names("phase", rank=1)
        elif last is None or last in (",", "with"):
            if last is None:
                self.words(["self"], "builtin", 2, "every two shapes of one robot")
            self.shape_sets()
        elif last == "if":
            self.names("flag", rank=1)
        elif last == "except":
            self.words(["in"], rank=1)
        elif last in ("margin", "allowance", "activation", "gain"):
            self.expression()
        else:
            if "with" not in texts and texts != ["self"] and not (
                    set(texts) & set(AVOID_OPTIONS)):
                self.words(["with"], rank=1)
            self.avoid_tail(rest)

    def avoid_tail(self, rest: list[Token]) -> None:
        texts = [t.text for t in rest]
        if "except" not in texts:
            self.words([o for o in AVOID_OPTIONS if o not in texts], rank=2)

    def s_clearance(self, rest: list[Token]) -> None:
        texts = [t.text for t in rest]
        if len(rest) == 1:
            self.words([":"], "operator", 1)
        elif len(rest) >= 2 and texts[-1] in (":", ",", "with"):
            self.shape_sets()
        elif len(rest) >= 3 and "with" not in texts:
            self.words(["with"], rank=1)


class _Completer(_CollisionStatements):
    """What may come next in the statement being typed: one method per statement
    keyword (``s_KEYWORD``) over the statement's tokens after the keyword."""

    def run(self) -> list[Entry]:
        stmt, block = self.ctx.stmt, self.ctx.block
        if self.after_value():
            return self.out
        if not stmt:
            self.words(BLOCK_STATEMENTS.get(block, TOP), rank=1)
            return self.out
        head = stmt[0].text
        rest = stmt[1:]
        if not rest and head in _DECLARING:
            return self.out  # a new name is being typed: nothing to offer
        method = getattr(self, f"s_{head}", None)
        if method is not None:
            method(rest)
        if not self.out or self.complete_enough(head, rest):
            self.words(BLOCK_STATEMENTS.get(block, TOP), rank=7)
        return self.out

    def after_value(self) -> bool:
        """After a number, `]` or `)` of an expression: units (and what may follow)."""
        stmt = self.ctx.stmt
        last = stmt[-1] if stmt else None
        if last is None or not (last.kind == "number" or last.text in ("]", ")")):
            return False
        if last.text == ")" and stmt[0].text == "chain":
            return False
        self.units(_expected_dims(stmt))
        if self.ctx.glued_to is None:
            head = stmt[0].text
            if head == "constraint":
                self.constraint_tail(stmt[1:])
            elif head == "avoid":
                self.avoid_tail(stmt[1:])
            elif head in ("object", "frame", "base"):
                self.words(["rpy", "quat"], rank=6)
        return True

    def complete_enough(self, head: str, rest: list[Token]) -> bool:
        """Whether the statement may end here, so that a new one may start."""
        if not rest or head not in ("constraint", "chain", "frame", "object", "output"):
            return False
        last = rest[-1]
        return len(rest) >= 3 and (last.kind in ("name", "number", "unit", "string")
                                   or last.text in ("]", ")"))

    def orientation(self, rest: list[Token]) -> bool:
        """After a position (a value, maybe with its unit): `rpy` or `quat` may follow."""
        last = rest[-1] if rest else None
        texts = [t.text for t in rest]
        if last is None or "rpy" in texts or "quat" in texts:
            return False
        if last.kind in ("unit", "number") or last.text in ("]", ")"):
            self.words(["rpy", "quat"], rank=1)
            return True
        return False

    def s_flag(self, rest: list[Token]) -> None:
        if rest and rest[-1].text == "=":
            self.words(["on", "off", "true", "false"], rank=1)

    def s_const(self, rest: list[Token]) -> None:
        if rest and any(t.text == "=" for t in rest):
            self.expression()

    s_param = s_const

    def s_column(self, rest: list[Token]) -> None:
        self.expression()

    s_offset = s_column

    def s_robot(self, rest: list[Token]) -> None:
        if len(rest) == 1:
            self.words(["from"], rank=1)

    def s_group(self, rest: list[Token]) -> None:
        if len(rest) >= 2 and rest[-1].text in ("=", ","):
            self.joints(self.ctx.block_name or None, groups=False)

    def s_initial(self, rest: list[Token]) -> None:
        if not rest:
            self.joints(self.ctx.block_name or None)
        elif rest[-1].text == "=" or len(rest) > 2:
            self.expression()

    s_weight = s_initial

    def s_base(self, rest: list[Token]) -> None:
        if not rest:
            self.words(["at"], rank=1)
        elif not self.orientation(rest) and rest[-1].text in ("at", "rpy", "quat"):
            self.expression()

    def s_object(self, rest: list[Token]) -> None:
        if self.orientation(rest):
            return
        if len(rest) == 1:
            self.words(["param", "at"], rank=1)
        elif rest and rest[-1].text == "param":
            self.words(["at"], rank=1)
        elif rest and rest[-1].text in ("at", "rpy", "quat"):
            self.expression()

    def s_frame(self, rest: list[Token]) -> None:
        if not rest:  # the name is being typed
            return
        texts = [t.text for t in rest]
        if "at" in texts and self.orientation(rest):
            return
        if len(rest) == 1:
            self.words(["on"], rank=1)
        elif texts[-1] == "on":
            self.names("object", "robot", rank=2)
            self.words(["world"], "builtin", 2)
        elif len(rest) == 3 and texts[1] == "on":
            if texts[2] in self.d.of("robot"):
                self.words(list(PART_KINDS), rank=1)
            else:
                self.words(["at", "rpy", "quat"], rank=1)
        elif texts[-1] in PART_KINDS and len(rest) >= 2 and rest[-2].kind == "name":
            self.model_names(PART_KINDS[texts[-1]], texts[-1], rest[-2].text)
        elif len(rest) == 5 and texts[3] in PART_KINDS:
            self.words(["at", "rpy", "quat"], rank=1)
        elif texts[-1] in ("at", "rpy", "quat"):
            self.expression()

    def s_chain(self, rest: list[Token]) -> None:
        if not rest:  # the name is being typed
            return
        texts = [t.text for t in rest]
        if len(rest) == 1:
            self.words([":"], "operator", 1)
        elif texts[-1] == ":":
            self.words(CHAIN_TYPES, "chain-type", 1)
        elif len(rest) == 3 or texts[-1] == "->":
            self.frames()
        elif len(rest) == 4:
            self.words(["->"], "operator", 1)
        elif "(" in texts:
            ctype = texts[2] if len(texts) > 2 else ""
            if ctype == "custom":
                if texts[-1] in ("(", ","):
                    self.words(MOTIONS, "motion", 1)
            elif texts[-1] in ("(", ","):
                from ...model.chains import CHAIN_KINDS

                kind = CHAIN_KINDS.get(ctype)
                if kind is not None:
                    self.words(list(kind.coordinates), "coord", 1, f"{ctype} coordinate")

    def s_output(self, rest: list[Token]) -> None:
        if rest and rest[-1].text == "=":
            self.refs()
        else:
            self.dotted(rest)

    def s_index(self, rest: list[Token]) -> None:
        if not rest:  # the name is being typed
            return
        texts = [t.text for t in rest]
        if len(rest) == 1:
            self.words([":"], "operator", 1)
        elif texts[-1] == ":":
            from ...model.indices import INDEX_KINDS

            self.words(list(INDEX_KINDS), "index-kind", 1)
        elif texts[-1] in ("of", "in"):
            self.frames(world=texts[-1] == "in")
        elif texts[-1] == "using":
            self.joints()
        elif texts[-1] in ("along", "weights", "damping"):
            self.expression()
        else:
            used = set(texts)
            self.words([o for o in INDEX_OPTIONS if o not in used], rank=1)

    def s_synergy(self, rest: list[Token]) -> None:
        if len(rest) == 1:
            self.words(["on"], rank=1)
        elif rest and rest[-1].text == "on":
            self.names("group", rank=1)

    def s_constraint(self, rest: list[Token]) -> None:
        if not rest:  # the name is being typed
            return
        texts = [t.text for t in rest]
        if len(rest) == 1:
            self.words([":"], "operator", 1)
        elif texts[-1] == ":":
            self.refs(synergies=True)
        elif self.dotted(rest):
            return
        elif len(rest) >= 3 and texts[-1] not in ("->", "in") and "->" not in texts \
                and "in" not in texts:
            self.words(["->", "in"], "operator", 1)
        elif texts[-1] == "->":
            self.words(["hold", "ramp", "smooth"], rank=2)
            self.expression()
        elif texts[-1] in ("ramp", "smooth"):
            self.words(["by"], rank=1)
            self.expression()
        elif texts[-1] == "if":
            self.names("flag", rank=1)
        elif texts[-1] in ("in", "to", "over", "by", "gain", "priority", "weight",
                           "damping"):
            self.expression()
        else:
            self.constraint_tail(rest)

    def constraint_tail(self, rest: list[Token]) -> None:
        texts = [t.text for t in rest]
        if any(t in ("ramp", "smooth") for t in texts):
            if "to" not in texts and "by" not in texts:
                self.words(["to"], rank=1)
            elif "over" not in texts:
                self.words(["over"], rank=1)
        self.words([o for o in CONSTRAINT_OPTIONS if o not in texts], rank=2)

    def dotted(self, rest: list[Token]) -> bool:
        """After ``NAME .``: a chain's coordinates or, after ``q.``, joints and groups."""
        if len(rest) < 2 or rest[-1].text != "." or rest[-2].kind not in ("name", "keyword"):
            return False
        owner = rest[-2].text
        if owner == "q":
            self.joints()
            return True
        ctype, listed = self.d.chains.get(owner, ("", []))
        coords = listed
        if not coords:
            from ...model.chains import CHAIN_KINDS

            kind = CHAIN_KINDS.get(ctype)
            coords = list(kind.coordinates) if kind is not None else []
        self.words(coords, "coord", 1, f"coordinate of {owner}")
        return True

    def s_position(self, rest: list[Token]) -> None:
        if not rest:
            self.joints()
        elif len(rest) == 1:
            self.words(["in"] if self.ctx.stmt[0].text == "position" else ["<="],
                       "keyword", 1)
        else:
            self.expression()

    s_velocity = s_position

    def s_gain(self, rest: list[Token]) -> None:
        self.expression()

    def s_activate(self, rest: list[Token]) -> None:
        if not rest or rest[-1].text == ",":
            self.words(self.d.of("constraint"), "constraint", 1)

    def s_next(self, rest: list[Token]) -> None:
        texts = [t.text for t in rest]
        if not rest:
            self.names("phase", rank=1)
        elif len(rest) == 1:
            self.words(["when"], rank=1)
        elif self.dotted(rest):
            return
        elif texts[-1] in ("when", "and", "or", "not", "("):
            self.refs()
            self.words(["elapsed", "not"], rank=2)
        elif texts[-1] in ("<", "<=", ">", ">=", "of", "within"):
            self.expression()
        else:
            self.words(["within", "and", "or"], rank=2)


def _unit_detail(word: str) -> str:
    from .units import dims_name

    scale, dims = unit(word)
    return f"{dims_name(dims)}; x {scale:.6g} in SI"


def _expected_dims(stmt: list[Token]) -> Dims | None:
    """The dimensions a value at the end of ``stmt`` is likely to have (to rank units)."""
    keys = [t.text for t in stmt if t.kind == "keyword"]
    last = keys[-1] if keys else ""
    if last in ("gain",):
        return _RATE
    if last in ("margin", "allowance", "activation"):
        return _LENGTH
    if last in ("over", "elapsed"):
        return _TIME
    if last in ("rpy",):
        return _ANGLE
    if last in ("at", "position"):
        return _LENGTH
    return None

