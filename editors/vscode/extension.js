// The VS Code side of `itascc lsp`: starts the language server over stdio for .itasc
// files. Highlighting comes from syntaxes/itasc.tmLanguage.json (no server needed);
// everything else (diagnostics, hover, completion, navigation, rename, formatting,
// semantic tokens) comes from the server.
"use strict";

const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const config = vscode.workspace.getConfiguration("itasc");
  const command = config.get("server.command", "itascc");
  const args = config.get("server.args", ["lsp"]);
  // No `transport` option: the server speaks on stdin/stdout by default.
  const serverOptions = { command, args };
  const clientOptions = {
    documentSelector: [
      { scheme: "file", language: "itasc" },
      { scheme: "untitled", language: "itasc" },
    ],
  };
  client = new LanguageClient("itasc", "itascc language server", serverOptions, clientOptions);
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
