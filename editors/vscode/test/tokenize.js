// Tokenizes spec files with the extension's TextMate grammar, through the engine VS Code
// uses (vscode-textmate on vscode-oniguruma), and reports, per file, every non-blank
// character whose only scope is the file's root scope, and every character scoped as
// invalid. Output: one JSON object on stdout. Used by tests/test_textmate.py.
//
//   node tokenize.js MODULES_DIR GRAMMAR FILE...
"use strict";

const fs = require("fs");
const path = require("path");

async function main() {
  const [modules, grammarPath, ...files] = process.argv.slice(2);
  const vsctm = require(path.resolve(modules, "vscode-textmate"));
  const oniguruma = require(path.resolve(modules, "vscode-oniguruma"));
  const wasm = fs.readFileSync(path.join(modules, "vscode-oniguruma", "release", "onig.wasm"));
  await oniguruma.loadWASM(wasm.buffer.slice(wasm.byteOffset, wasm.byteOffset + wasm.byteLength));
  const registry = new vsctm.Registry({
    onigLib: Promise.resolve({
      createOnigScanner: (patterns) => new oniguruma.OnigScanner(patterns),
      createOnigString: (s) => new oniguruma.OnigString(s),
    }),
    loadGrammar: async () =>
      vsctm.parseRawGrammar(fs.readFileSync(grammarPath, "utf8"), grammarPath),
  });
  const grammar = await registry.loadGrammar("source.itasc");
  const report = {};
  for (const file of files) {
    const lines = fs.readFileSync(file, "utf8").split(/\r?\n/);
    let state = vsctm.INITIAL;
    const bare = [];
    const invalid = [];
    const scopes = {};
    lines.forEach((line, i) => {
      const r = grammar.tokenizeLine(line, state);
      for (const t of r.tokens) {
        const text = line.slice(t.startIndex, t.endIndex);
        const deeper = t.scopes.filter((s) => s !== "source.itasc");
        for (let k = 0; k < text.length; k++) {
          if (/\s/.test(text[k])) continue;
          if (deeper.length === 0) bare.push([i + 1, t.startIndex + k + 1, text[k]]);
        }
        if (deeper.some((s) => s.startsWith("invalid"))) invalid.push([i + 1, t.startIndex + 1, text]);
        if (text.trim()) scopes[text.trim()] = scopes[text.trim()] || deeper[deeper.length - 1];
      }
      state = r.ruleStack;
    });
    report[file] = { lines: lines.length, bare, invalid, scopes };
  }
  process.stdout.write(JSON.stringify(report));
}

main().catch((e) => {
  process.stderr.write(String(e && e.stack ? e.stack : e) + "\n");
  process.exit(1);
});
