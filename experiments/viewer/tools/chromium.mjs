// Drives headless Chromium over the DevTools protocol, without dependencies (Node >= 20 with
// --experimental-websocket, or >= 22): the viewer's browser test and benchmarks use it.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// Starts Chromium with software WebGL (SwiftShader) and a window of width x height CSS pixels.
// Throws an Error whose message starts with "chromium:" when it cannot start.
export async function launch({ width = 800, height = 600, chromium } = {}) {
  if (typeof WebSocket === 'undefined')
    throw new Error(`chromium: node ${process.version} has no WebSocket (node >= 20.10 with ` +
      '--experimental-websocket, or >= 22)');
  const binary = chromium || process.env.SG_CHROMIUM || 'chromium';
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'sg-chromium-'));
  const args = ['--headless=new', '--no-sandbox', '--use-angle=swiftshader',
    '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist', '--remote-debugging-port=0',
    `--user-data-dir=${profile}`, `--window-size=${width},${height}`, '--hide-scrollbars',
    '--no-first-run', '--no-default-browser-check', '--mute-audio', 'about:blank'];
  const proc = spawn(binary, args, { stdio: ['ignore', 'ignore', 'pipe'] });
  let stderr = '';
  proc.stderr.on('data', (d) => { stderr += d; });
  let failed = null;
  proc.on('error', (e) => { failed = e; });
  proc.on('exit', (code) => { failed = failed || new Error(`exited with ${code}`); });
  const portFile = path.join(profile, 'DevToolsActivePort');
  for (let i = 0; !fs.existsSync(portFile); ++i) {
    if (failed || i > 300) {
      proc.kill('SIGKILL');
      throw new Error(`chromium: ${binary} did not start (${failed ? failed.message : 'timeout'})` +
        (stderr ? `: ${stderr.split('\n').slice(-3).join(' ')}` : ''));
    }
    await sleep(100);
  }
  await sleep(100);
  const port = fs.readFileSync(portFile, 'utf8').split('\n')[0].trim();
  const targets = await (await fetch(`http://127.0.0.1:${port}/json/list`)).json();
  const page = targets.find((t) => t.type === 'page');
  const ws = new WebSocket(page.webSocketDebuggerUrl);
  await new Promise((resolve, reject) => { ws.onopen = resolve; ws.onerror = reject; });
  let next = 0;
  const pending = new Map();
  const console_ = [];
  ws.onmessage = (m) => {
    const msg = JSON.parse(m.data);
    if (msg.id !== undefined && pending.has(msg.id)) {
      const { resolve, reject } = pending.get(msg.id);
      pending.delete(msg.id);
      if (msg.error) reject(new Error(`${msg.error.message}`));
      else resolve(msg.result);
    } else if (msg.method === 'Runtime.consoleAPICalled') {
      console_.push(msg.params.args.map((a) => a.value ?? a.description).join(' '));
    } else if (msg.method === 'Runtime.exceptionThrown') {
      console_.push('exception: ' + msg.params.exceptionDetails.exception?.description);
    }
  };
  const send = (method, params = {}) => new Promise((resolve, reject) => {
    const id = ++next;
    pending.set(id, { resolve, reject });
    ws.send(JSON.stringify({ id, method, params }));
  });
  await send('Runtime.enable');
  await send('Page.enable');
  await send('Emulation.setDeviceMetricsOverride',
    { width, height, deviceScaleFactor: 1, mobile: false });

  const browser = {
    send,
    console: console_,
    async open(url) { await send('Page.navigate', { url }); },
    // Evaluates an expression in the page (awaiting a promise) and returns its JSON value.
    async eval(expression) {
      const r = await send('Runtime.evaluate', { expression, awaitPromise: true, returnByValue: true });
      if (r.exceptionDetails)
        throw new Error(`page: ${r.exceptionDetails.exception?.description || r.exceptionDetails.text}`);
      return r.result.value;
    },
    // Polls `expression` until it is truthy; returns its value.
    async waitFor(expression, timeoutMs = 60000) {
      const start = Date.now();
      for (;;) {
        let v;
        try { v = await browser.eval(expression); } catch (e) { v = undefined; }
        if (v) return v;
        if (Date.now() - start > timeoutMs) throw new Error(`timed out waiting for ${expression}`);
        await sleep(50);
      }
    },
    async click(x, y) {
      for (const type of ['mousePressed', 'mouseReleased'])
        await send('Input.dispatchMouseEvent', { type, x, y, button: 'left', clickCount: 1 });
    },
    // A left-button drag from (x0, y0) to (x1, y1) in `steps` moves (orbits the camera).
    async drag(x0, y0, x1, y1, steps = 8) {
      await send('Input.dispatchMouseEvent', { type: 'mousePressed', x: x0, y: y0, button: 'left', buttons: 1, clickCount: 1 });
      for (let k = 1; k <= steps; ++k)
        await send('Input.dispatchMouseEvent', { type: 'mouseMoved', x: x0 + (x1 - x0) * k / steps,
          y: y0 + (y1 - y0) * k / steps, button: 'left', buttons: 1 });
      await send('Input.dispatchMouseEvent', { type: 'mouseReleased', x: x1, y: y1, button: 'left', buttons: 0, clickCount: 1 });
    },
    async screenshot(file) {
      const r = await send('Page.captureScreenshot', { format: 'png' });
      fs.writeFileSync(file, Buffer.from(r.data, 'base64'));
    },
    async close() {
      try { ws.close(); } catch (e) { /* gone already */ }
      proc.kill('SIGTERM');
      await new Promise((r) => { if (proc.exitCode !== null) r(); else proc.on('exit', r); setTimeout(r, 3000); });
      try { fs.rmSync(profile, { recursive: true, force: true, maxRetries: 5 }); } catch (e) { /* Chromium still writing */ }
    },
  };
  return browser;
}
