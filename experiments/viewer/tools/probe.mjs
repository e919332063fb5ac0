// Loads a `supergseg view` page in headless Chromium and runs a plan on it, printing what the page
// answered as JSON: the browser test and docs/benchmarks.md use it.
//
//   node --experimental-websocket probe.mjs PAGE_DIR PLAN.json > result.json
//
// PLAN: { "width": 960, "height": 600,
//         "queries": ["sheep", ...] | "all",            text queries, in order
//         "typed": ["sheep", ...],                       typed into the text box, then Enter
//         "clicks": [{ "view": 0, "x": 80, "y": 60, "level": "instance" }],   real mouse clicks;
//                    "orbit": [dx, dy] drags the camera away from the view first, "free": true
//                    leaves the preset with the camera where it is (both pick along the ray)
//         "regroup": [0.8, 0.95],                        tau_Hier values
//         "screenshots": [{ "view": 0, "text": "sheep", "color": "mask", "show": "alone",
//                           "file": "a.png" }],   colour and show mode kept when not given
//         "export": "sheep",                             the selection's PLY size after a query
//         "frame_cost": 4 }                              ms per drawn frame, 4 frames, nothing changed
// A page that reports an error gives { "state": "error", "error": "..." }. Exit code 3 when
// Chromium cannot start (the test then skips), 1 on other failures.
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import { launch } from './chromium.mjs';

const [dir, planFile] = process.argv.slice(2);
if (!dir || !planFile) {
  console.error('usage: probe.mjs PAGE_DIR PLAN.json');
  process.exit(1);
}
const plan = JSON.parse(fs.readFileSync(planFile, 'utf8'));
let browser;
try {
  browser = await launch({ width: plan.width || 960, height: plan.height || 600 });
} catch (e) {
  console.error(e.message);
  process.exit(3);
}
const out = {};
try {
  const start = Date.now();
  await browser.open(pathToFileURL(path.resolve(dir, 'index.html')).href + (plan.search || ''));
  const state = await browser.waitFor(
    "window.sgViewer && window.sgViewer.state !== 'loading' && window.sgViewer.state", plan.timeout_ms || 180000);
  out.state = state;
  if (state === 'error') {
    out.error = await browser.eval('window.sgViewer.error');
  } else {
    out.first_frame_ms = await browser.waitFor('window.sgViewer.timings.first_frame_ms', plan.timeout_ms || 180000);
    out.wall_to_first_frame_ms = Date.now() - start;
    out.timings = await browser.eval('sgViewer.timings');
    out.url_query = await browser.eval('sgViewer.lastQuery || null');  // from ?query=
    out.manifest = await browser.eval('({ superg: sgViewer.manifest.superg, gaussians: sgViewer.manifest.gaussians, queries: sgViewer.manifest.queries, queries_disabled: sgViewer.manifest.queries_disabled, views: sgViewer.manifest.views.length })');
    if (plan.frame_cost) {
      await new Promise((r) => setTimeout(r, 3000));  // the first frames' depth sort settles
      out.frame_cost_ms = await browser.eval(`sgViewer.frameCost(${plan.frame_cost})`);
    }
    let texts = plan.queries || [];
    if (texts === 'all') texts = await browser.eval('sgViewer.manifest.vocabulary');
    out.queries = [];
    for (const t of texts) out.queries.push(await browser.eval(`sgViewer.query(${JSON.stringify(t)})`));
    out.typed = [];
    for (const t of plan.typed || []) {
      await browser.eval("(() => { const e = document.getElementById('text'); e.value = ''; e.focus(); sgViewer.lastQuery = null; })()");
      await browser.send('Input.insertText', { text: t });
      for (const type of ['keyDown', 'keyUp'])
        await browser.send('Input.dispatchKeyEvent', { type, key: 'Enter', code: 'Enter', windowsVirtualKeyCode: 13 });
      out.typed.push(await browser.waitFor(`sgViewer.lastQuery && sgViewer.lastQuery.text === ${JSON.stringify(t)} && sgViewer.lastQuery`, 10000));
    }
    out.clicks = [];
    for (const c of plan.clicks || []) {
      await browser.eval(`(document.querySelector('input[name=level][value=${c.level || 'instance'}]').click(), sgViewer.setView(${c.view}), sgViewer.frames(1))`);
      if (c.free) await browser.eval('sgViewer.leavePreset()');
      if (c.orbit) {
        const m = await browser.eval(`sgViewer.pickPixel(${c.x}, ${c.y})`);
        await browser.drag(m.x, m.y, m.x + c.orbit[0], m.y + c.orbit[1]);
        await browser.eval('sgViewer.frames(1)');
      }
      const p = await browser.eval(`sgViewer.pickPixel(${c.x}, ${c.y})`);
      await browser.eval('window.sgViewer.lastClick = null');
      await browser.click(p.x, p.y);
      out.clicks.push({ ...c, ...(await browser.waitFor('window.sgViewer.lastClick', 10000)) });
    }
    out.regroup = [];
    for (const tau of plan.regroup || []) out.regroup.push(await browser.eval(`sgViewer.regroup(${tau})`));
    out.screenshots = [];
    for (const s of plan.screenshots || []) {
      const color = s.color ? `document.getElementById('color').value = ${JSON.stringify(s.color)}, document.getElementById('color').onchange(), ` : '';
      const show = s.show ? `document.querySelector('input[name=show][value=${s.show}]').click(), ` : '';
      await browser.eval(`(sgViewer.setView(${s.view}), ${color}${show}${s.text ? `sgViewer.query(${JSON.stringify(s.text)})` : 'null'})`);
      await browser.eval(`sgViewer.frames(${s.frames || 4}).then(() => sgViewer.drawnFrame())`);
      const rect = await browser.eval("(() => { const r = document.getElementById('canvas').getBoundingClientRect(); return { x: r.left, y: r.top, width: r.width, height: r.height }; })()");
      await browser.screenshot(s.file);
      out.screenshots.push({ ...s, rect });
    }
    if (plan.export) {
      await browser.eval(`sgViewer.query(${JSON.stringify(plan.export)})`);
      out.export = await browser.eval('sgViewer.exportSelection()');
    }
  }
} catch (e) {
  out.failure = e.message;
  out.console = browser.console;
}
await browser.close();
console.log(JSON.stringify(out, null, 1));
process.exit(out.failure ? 1 : 0);
