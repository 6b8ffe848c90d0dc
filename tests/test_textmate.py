"""The VS Code extension's TextMate grammar, run through a real TextMate engine.

``editors/vscode/test/tokenize.js`` tokenizes files with vscode-textmate on
vscode-oniguruma (the engine VS Code itself uses). Both are npm packages: on the first
run this test installs them, at pinned versions, into ``editors/vscode/.test-cache/``
(git-ignored) and reuses them afterwards. Where node or npm is missing, or the registry
cannot be reached, the test is skipped with the reason.

Every spec in ``specs/``, ``examples/specs/`` and ``tests/specs/`` must come out with each
non-blank character in a scope beyond the root ``source.itasc``, none of them scoped as
invalid, and the words that matter in the scopes they should have.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXT = ROOT / "editors" / "vscode"
CACHE = EXT / ".test-cache"
GRAMMAR = EXT / "syntaxes" / "itasc.tmLanguage.json"
PACKAGES = ("vscode-textmate@9.2.0", "vscode-oniguruma@2.0.1")
SPECS = sorted(p for d in ("specs", "examples/specs", "tests/specs")
               for p in (ROOT / d).glob("*.itasc"))


def _modules() -> Path:
    """node_modules with the engine, installed on first use; skip if it cannot be."""
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        pytest.skip("node and npm are needed for the TextMate test")
    modules = CACHE / "node_modules"
    stamp = CACHE / "installed.txt"
    if stamp.is_file() and stamp.read_text() == "\n".join(PACKAGES):
        return modules
    CACHE.mkdir(parents=True, exist_ok=True)
    try:
        r = subprocess.run([npm, "install", "--no-save", "--no-audit", "--no-fund",
                            "--prefix", str(CACHE), *PACKAGES],
                           capture_output=True, text=True, timeout=180)
    except subprocess.TimeoutExpired:
        pytest.skip("npm install of the TextMate engine timed out (no registry?)")
    if r.returncode != 0:
        pytest.skip(f"npm install of the TextMate engine failed: {r.stderr.strip()[-300:]}")
    stamp.write_text("\n".join(PACKAGES))
    return modules


def _tokenize(files: list[Path]) -> dict[str, dict]:
    modules = _modules()
    r = subprocess.run(["node", str(EXT / "test" / "tokenize.js"), str(modules), str(GRAMMAR),
                        *map(str, files)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_every_character_of_every_spec_gets_a_scope():
    assert len(SPECS) >= 5
    report = _tokenize(SPECS)
    for path in SPECS:
        res = report[str(path)]
        assert res["lines"] > 5
        assert not res["bare"], (path.name, res["bare"][:5])
        assert not res["invalid"], (path.name, res["invalid"][:5])


def test_the_words_that_matter_get_their_scopes():
    res = _tokenize([ROOT / "specs" / "pinch_grasp.itasc"])
    scopes = next(iter(res.values()))["scopes"]
    expect = {
        "constraint": "keyword.declaration.itasc", "k_wrist": "entity.name.itasc",
        "1/s": "keyword.other.unit.itasc", "1.0": "constant.numeric.itasc",
        "deg": "keyword.other.unit.itasc", "gain": "keyword.other.itasc",
        "cylindrical": "support.type.itasc", "->": "keyword.operator.itasc",
        "on": "constant.language.itasc", "site": "keyword.other.itasc",
        "pi": "variable.language.itasc",
        "\"models/lwr_sdh.xml\"": "string.quoted.double.itasc",
        "arm_j1": "variable.other.itasc",
    }
    for word, scope in expect.items():
        assert scopes.get(word) == scope, (word, scopes.get(word))
    assert any(k.startswith("# Pinch grasp") and v.startswith("comment.line")
               for k, v in scopes.items())


def test_the_grammar_knows_every_keyword_of_the_language():
    """A keyword added to grammar/itasc.lark must be added to the TextMate grammar."""
    words = set(re.findall(r'"([a-z]+)"', (ROOT / "grammar" / "itasc.lark").read_text()))
    rules = json.loads(GRAMMAR.read_text())["repository"]
    known = set()
    for name in ("keyword", "constant"):
        known |= set(re.findall(r"[a-z]+", rules[name]["match"].replace(r"\b", " ")))
    assert words - known == set()
