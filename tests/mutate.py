"""Spec mutations for robustness tests: token, line and byte edits of valid specs.

Deterministic for a given seed, so a failure found once is found again.
"""

from __future__ import annotations

import random
import re

_TOKEN = re.compile(r'"[^"\n]*"|[A-Za-z_][A-Za-z0-9_]*|[0-9]+(?:\.[0-9]*)?(?:[eE][+-]?[0-9]+)?'
                    r"|->|<=|>=|\S")

KEYWORDS = ("task flag const param robot from group initial weight base scene object at "
            "frame on site link rpy quat chain output index of in along using weights damping "
            "synergy column offset constraint ramp smooth to over gain priority if limits "
            "position velocity phase activate next when and or not elapsed within pi world q "
            "cartesian cylindrical spherical custom manipulability deg rad m mm s 1/s").split()

ODD = ["", "{", "}", "[", "]", "(", ")", ",", ":", "->", "=", "-", "*", "/", "#", '"', "\\",
       "0", "-0", "1e400", "-1e-400", "1e308", "nan", "inf", "999999999999999999999",
       "0.0000001", "\t", "\n", "é", "\u202e", "\x00", "\x7f", "..", "q.", ".", "a" * 300,
       "[" * 200, "(" * 500 + "1" + ")" * 500]


def tokens(text: str) -> list[tuple[int, int]]:
    return [(m.start(), m.end()) for m in _TOKEN.finditer(text)]


def mutate(text: str, rng: random.Random) -> str:
    toks = tokens(text)
    lines = text.split("\n")
    op = rng.randrange(12)
    if op == 0 and toks:  # delete a token
        a, b = rng.choice(toks)
        return text[:a] + text[b:]
    if op == 1 and toks:  # replace a token by a keyword or another token of the spec
        a, b = rng.choice(toks)
        other = rng.choice(KEYWORDS) if rng.random() < 0.5 else text[slice(*rng.choice(toks))]
        return text[:a] + other + text[b:]
    if op == 2 and toks:  # insert odd text
        a, _ = rng.choice(toks)
        return text[:a] + rng.choice(ODD) + " " + text[a:]
    if op == 3 and len(toks) > 1:  # swap two tokens
        (a, b), (c, d) = sorted(rng.sample(toks, 2))
        return text[:a] + text[c:d] + text[b:c] + text[a:b] + text[d:]
    if op == 4:  # truncate
        return text[: rng.randrange(len(text) + 1)]
    if op == 5 and lines:  # delete a line
        del lines[rng.randrange(len(lines))]
        return "\n".join(lines)
    if op == 6 and lines:  # duplicate a line
        i = rng.randrange(len(lines))
        lines.insert(i, lines[i])
        return "\n".join(lines)
    if op == 7 and len(lines) > 1:  # swap two lines
        i, j = rng.sample(range(len(lines)), 2)
        lines[i], lines[j] = lines[j], lines[i]
        return "\n".join(lines)
    if op == 8:  # flip bytes
        data = bytearray(text.encode())
        for _ in range(rng.randint(1, 5)):
            if data:
                data[rng.randrange(len(data))] = rng.randrange(256)
        return data.decode("utf-8", "replace")
    if op == 9:  # change a number
        nums = [m for m in re.finditer(r"[0-9]+(?:\.[0-9]+)?", text)]
        if nums:
            m = rng.choice(nums)
            new = rng.choice(["0", "-1", "1e9", "1e-9", "3.5", "1e400", "-0.0", "7"])
            return text[: m.start()] + new + text[m.end():]
    if op == 10 and toks:  # several token edits at once
        for _ in range(rng.randint(2, 6)):
            text = mutate(text, rng)
        return text
    # splice a random piece of the spec elsewhere
    if text:
        a = rng.randrange(len(text))
        b = min(len(text), a + rng.randint(1, 80))
        c = rng.randrange(len(text))
        return text[:c] + text[a:b] + text[c:]
    return text
