// The sdflang extension's client: runs the language server, `sdflang lsp`, over stdio for the
// .sdf documents (the `sdf` language of package.json), and starts it again when the setting
// `sdflang.path` (the executable) changes.
"use strict";

const vscode = require("vscode");
const { LanguageClient, TransportKind } = require("vscode-languageclient/node");

let client;
let output;

/** Start a client of the server that `sdflang.path` names, run with the argument `lsp`. A
 * server that does not start is reported by the client itself (a notification, and the
 * output channel "sdflang"); the extension stays active, waiting for another path. */
async function startClient() {
  const command = vscode.workspace.getConfiguration("sdflang").get("path", "sdflang");
  const server = { command, args: ["lsp"], transport: TransportKind.stdio };
  client = new LanguageClient("sdflang", "sdflang", { run: server, debug: server }, {
    documentSelector: [{ language: "sdf" }],
    outputChannel: output,
  });
  try {
    await client.start();
  } catch {
    // already reported by the client
  }
}

/** Stop the client's server, if it is running. */
async function stopClient() {
  const running = client;
  client = undefined;
  if (running && running.isRunning()) {
    await running.stop();
  }
}

async function activate(context) {
  output = vscode.window.createOutputChannel("sdflang");
  context.subscriptions.push(output, vscode.workspace.onDidChangeConfiguration(async (event) => {
    if (event.affectsConfiguration("sdflang.path")) {
      await stopClient();
      await startClient();
    }
  }));
  await startClient();
}

function deactivate() {
  return stopClient();
}

module.exports = { activate, deactivate };
