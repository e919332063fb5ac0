// The SuperGSeg viewer: the run's neural Gaussians as splats (Spark, a three.js Gaussian-splat
// renderer), text queries answered in the page from the SuperGs' language features, clicks that
// select the instance or part under the pointer, regrouping of the parts at another tau_Hier, and
// the selection's export as a 3DGS PLY. window.sgViewer exposes the same actions to scripts (the
// browser test and the benchmarks drive the page through it).
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { RgbaArray, SparkRenderer, SplatMesh } from '@sparkjsdev/spark';
import { applyView, rasterCamera, setIntrinsics } from './camera.js';
import { idColor, ramp } from './colors.js';
import { loadData } from './data.js';
import { regroupParts } from './grouping.js';
import { pickAlongRay } from './pick.js';
import { parsePly, plyOfSubset } from './ply.js';
import { negativeCosines, relevance as relevanceOf, selectByRelevance } from './query.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const C0 = 0.28209479177387814;

function fail(message) {
  const e = $('error');
  e.textContent = message;
  e.hidden = false;
  api.state = 'error';
  api.error = message;
}

const api = { state: 'loading', error: null, timings: {} };
window.sgViewer = api;

async function main() {
  if (location.protocol !== 'file:' && location.protocol !== 'http:' && location.protocol !== 'https:')
    throw new Error(`unexpected page address ${location.href}`);
  const { manifest: m, arrays } = await loadData((done, total) => {
    $('status').textContent = `loading data ${done}/${total}`;
  });
  api.manifest = m;
  api.timings.data_ms = performance.now();
  const ply = parsePly(arrays.get('scene.ply'));
  const S = m.superg;
  const views = m.views;
  if (!views.length) throw new Error('data/viewer.js lists no test-view camera');
  const view0 = views[0];
  const instanceOf = arrays.get('superg_instance');
  const storedPart = arrays.get('superg_part');
  const hierarchical = arrays.get('superg_hierarchical');
  const hdim = m.files.superg_hierarchical.shape[1];
  const graph = { instanceOf, numInstances: m.instances, hierarchical, dim: hdim,
    anchors: arrays.get('superg_anchors'), partEdges: arrays.get('part_edges'),
    linkage: m.grouping.linkage };
  const state = {
    partOf: storedPart, numParts: m.parts, tauHier: m.grouping.tau_hier,
    color: params.get('color') || 'rgb', show: 'all', level: params.get('level') || 'instance',
    selection: null,  // { kind, superg, instance, part, text, relevance }
    relevance: null, view: 0,
  };

  // Renderer: one canvas at the test views' aspect, pixel ratio 1 (software WebGL is the case to
  // be fast for).
  const canvas = $('canvas');
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  const bg = m.background;
  renderer.setClearColor(new THREE.Color().setRGB(bg[0], bg[1], bg[2], THREE.SRGBColorSpace), 1);
  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(50, view0.width / view0.height, 0.05, 100);
  // As the project's rasterizer draws: splats cut at 3 sigma, alpha >= 1/255, sorted by view depth
  // (not radially), no level of detail; Spark's default 0.3 px blur is 3DGS's low-pass already.
  const spark = new SparkRenderer({ renderer, maxStdDev: 3, minAlpha: 1 / 255, sortRadial: false, enableLod: false });
  scene.add(spark);
  const mesh = new SplatMesh({ fileBytes: arrays.get('scene.ply').slice(), fileType: 'ply' });
  mesh.enableLod = false;
  scene.add(mesh);

  // Per-Gaussian colours as the renderer's RGBA override, rebuilt on every change.
  const N = ply.count;
  const base = new Uint8Array(4 * N);
  for (let i = 0; i < N; ++i) {
    for (let c = 0; c < 3; ++c) base[4 * i + c] = Math.round(255 * Math.min(1, Math.max(0, 0.5 + C0 * ply.dc[c][i])));
    base[4 * i + 3] = Math.round(255 / (1 + Math.exp(-ply.opacity[i])));
  }
  const rgba = new RgbaArray({ array: new Uint8Array(4 * N), count: N });
  await mesh.initialized;
  api.timings.splats_ms = performance.now();
  mesh.splatRgba = rgba;
  mesh.updateGenerator();

  function selectedSuperGs() {
    const chosen = new Uint8Array(S);
    const sel = state.selection;
    if (!sel) return null;
    for (let j = 0; j < S; ++j)
      chosen[j] = state.level === 'part' && sel.kind === 'click'
        ? state.partOf[j] === state.partOf[sel.superg]
        : instanceOf[j] === instanceOf[sel.superg];
    return chosen;
  }

  function recolor() {
    const out = rgba.array;
    // The mask mode draws on black, so that a pixel's grey level is the selection's blend weight.
    const clear = state.color === 'mask' ? [0, 0, 0] : bg;
    renderer.setClearColor(new THREE.Color().setRGB(clear[0], clear[1], clear[2], THREE.SRGBColorSpace), 1);
    const chosen = selectedSuperGs();
    const palette = (id) => idColor(id).map((v) => Math.round(255 * v));
    const cache = new Map();
    const colorOf = (key, id) => {
      const k = key + id;
      if (!cache.has(k)) cache.set(k, palette(id));
      return cache.get(k);
    };
    for (let i = 0; i < N; ++i) {
      const j = ply.superg[i];
      let r = base[4 * i], g = base[4 * i + 1], b = base[4 * i + 2], a = base[4 * i + 3];
      switch (state.color) {
        case 'superg': [r, g, b] = colorOf('s', j); break;
        case 'instance': [r, g, b] = colorOf('i', instanceOf[j]); break;
        case 'part': [r, g, b] = colorOf('p', state.partOf[j]); break;
        case 'relevance':
          if (state.relevance) [r, g, b] = ramp(state.relevance[j]).map((v) => Math.round(255 * v));
          break;
        case 'mask': r = g = b = chosen && chosen[j] ? 255 : 0; break;
        default: break;
      }
      if (chosen) {
        const on = chosen[j] === 1;
        if ((state.show === 'hide' && on) || (state.show === 'alone' && !on)) a = 0;
        else if (!on && state.color !== 'mask') {  // dim the rest, towards grey
          r = 0.3 * r + 40; g = 0.3 * g + 40; b = 0.3 * b + 40;
        }
      }
      out[4 * i] = r; out[4 * i + 1] = g; out[4 * i + 2] = b; out[4 * i + 3] = a;
    }
    rgba.needsUpdate = true;
    mesh.updateVersion();
    requestRender();
  }

  // Rendering on demand: a change asks for a few frames, as the renderer sorts asynchronously.
  let pending = 0, frames = 0, firstFrameAt = -1;
  const frameWaiters = [];
  function requestRender(n = 3) {
    const idle = pending === 0;
    pending = Math.max(pending, n);
    if (idle) requestAnimationFrame(frame);
  }
  const gl = renderer.getContext();
  const pixel = new Uint8Array(4);
  function frame() {
    controls.update();
    const withSplats = spark.activeSplats > 0;  // what this frame draws (set by the last sort)
    renderer.render(scene, camera);
    ++frames;
    if (firstFrameAt < 0) {
      // The first frame is the first with splats in it: Spark draws none until its first depth
      // sort is done. Reading a pixel back waits until the frame is drawn.
      if (withSplats) {
        gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
        firstFrameAt = performance.now();
        api.timings.first_frame_ms = firstFrameAt;
        $('status').textContent = `${N} Gaussians, ${S} SuperGs; first frame at ${(firstFrameAt / 1000).toFixed(2)} s`;
      } else if (pending <= 1) pending = 2;
    }
    for (let k = frameWaiters.length - 1; k >= 0; --k)
      if (frames >= frameWaiters[k].at) { frameWaiters[k].resolve(); frameWaiters.splice(k, 1); }
    if (--pending > 0 || frameWaiters.length) requestAnimationFrame(frame);
    else pending = 0;
  }
  api.frames = (n = 3) => new Promise((resolve) => {
    frameWaiters.push({ at: frames + n, resolve });
    requestRender(n);
  });
  // The render call returns once the commands are queued, and gl.finish() does not wait for a
  // software GPU either: reading a pixel back does, so a frame is timed until its pixels exist.
  const drawn = () => gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
  api.drawnFrame = async () => { await api.frames(1); drawn(); };
  // Milliseconds per frame drawn with nothing changed, n frames (the benchmark's frame cost).
  api.frameCost = async (n = 4) => {
    const ms = [];
    for (let k = 0; k < n; ++k) {
      const t0 = performance.now();
      await api.drawnFrame();
      ms.push(performance.now() - t0);
    }
    return ms;
  };

  // Layout: the canvas fills the stage at the views' aspect.
  function layout() {
    const stage = $('stage');
    const aw = stage.clientWidth, ah = stage.clientHeight;
    const s = Math.min(aw / view0.width, ah / view0.height);
    const w = Math.max(1, Math.floor(view0.width * s)), h = Math.max(1, Math.floor(view0.height * s));
    renderer.setSize(w, h, true);
    requestRender();
  }

  // Camera: presets at the test views; orbiting leaves the preset.
  const controls = new OrbitControls(camera, canvas);
  controls.enableDamping = false;
  let atPreset = true, moved = false;
  controls.addEventListener('change', () => { moved = true; requestRender(); });
  const centre = new THREE.Vector3();
  {
    const xs = Float32Array.from(ply.x).sort(), ys = Float32Array.from(ply.y).sort(), zs = Float32Array.from(ply.z).sort();
    centre.set(xs[N >> 1], ys[N >> 1], zs[N >> 1]);  // the median: robust to stray Gaussians
  }
  function setView(k) {
    const v = views[k];
    state.view = k;
    applyView(camera, v, 0.05, 100);
    const forward = new THREE.Vector3(0, 0, -1).applyQuaternion(camera.quaternion);
    const d = Math.max(0.1, centre.clone().sub(camera.position).dot(forward));
    controls.target.copy(camera.position).addScaledVector(forward, d);
    controls.update();
    applyView(camera, v, 0.05, 100);  // OrbitControls may nudge the pose: the preset is exact
    atPreset = true;
    $('view').value = String(k);
    requestRender();
  }
  api.setView = setView;

  // Text queries.
  const vocabulary = m.vocabulary;
  let language = null, ldim = 0, support = null, embeddings = null, negatives = [];
  if (m.queries) {
    language = arrays.get('superg_language');
    ldim = m.files.superg_language.shape[1];
    support = arrays.get('superg_support');
    embeddings = arrays.get('vocabulary');
    const rows = m.query.relevance_negatives.map((r) => embeddings.subarray(r * ldim, (r + 1) * ldim));
    negatives = negativeCosines(language, ldim, rows);  // the same for every query: once
  }
  function query(text) {
    if (!m.queries) throw new Error(`queries are disabled: ${m.queries_disabled}`);
    const row = vocabulary.indexOf(text);
    if (row < 0) throw new Error(`"${text}" is not in the run's text_features.json (${vocabulary.length} texts)`);
    const t0 = performance.now();
    const q = embeddings.subarray(row * ldim, (row + 1) * ldim);
    const rel = relevanceOf(language, ldim, q, negatives, m.query.relevance_temperature);
    const sel = selectByRelevance(rel, instanceOf, m.instances, support, m.query);
    const t1 = performance.now();
    state.relevance = rel;
    state.selection = { kind: 'query', text, ...sel, part: state.partOf[sel.superg] };
    recolor();
    const t2 = performance.now();
    const result = { text, superg: sel.superg, instance: sel.instance, relevance: sel.relevance,
      select_ms: t1 - t0, recolor_ms: t2 - t1 };
    $('query-result').textContent = `"${text}": instance ${sel.instance} (SuperG ${sel.superg}, ` +
      `relevance ${sel.relevance.toFixed(3)}), ${(t1 - t0).toFixed(1)} ms`;
    api.lastQuery = result;
    $('text').value = text;
    return result;
  }
  // Query, then wait for the frame that shows it to be drawn: the re-highlight time.
  api.query = async (text) => {
    const t0 = performance.now();
    const r = query(text);
    await api.drawnFrame();
    r.highlight_ms = performance.now() - t0;
    return r;
  };

  // Clicks: the pick buffer at a preset, the ray blend elsewhere.
  function pickAt(cssX, cssY) {
    const rect = canvas.getBoundingClientRect();
    const v = views[state.view];
    const px = Math.floor((cssX - rect.left) / rect.width * v.width);
    const py = Math.floor((cssY - rect.top) / rect.height * v.height);
    if (px < 0 || py < 0 || px >= v.width || py >= v.height) return null;
    let superg, how;
    if (atPreset) {
      superg = arrays.get(v.pick)[py * v.width + px];
      how = `pick buffer of ${v.name}`;
    } else {
      superg = pickAlongRay(ply, rasterCamera(camera, v), px, py, S);
      how = 'blend along the ray';
    }
    return { superg, px, py, how };
  }
  function select(superg, info) {
    if (superg < 0) {
      state.selection = null;
      $('click-result').textContent = `nothing is drawn at (${info.px}, ${info.py})`;
    } else {
      state.selection = { kind: 'click', superg, instance: instanceOf[superg], part: state.partOf[superg] };
      $('click-result').textContent = `(${info.px}, ${info.py}): SuperG ${superg}, instance ` +
        `${instanceOf[superg]}, part ${state.partOf[superg]} (${info.how})`;
    }
    api.lastClick = { superg, px: info.px, py: info.py, how: info.how,
      instance: superg >= 0 ? instanceOf[superg] : -1, part: superg >= 0 ? state.partOf[superg] : -1 };
    recolor();
  }
  let downAt = null;
  canvas.addEventListener('pointerdown', (e) => { downAt = [e.clientX, e.clientY]; moved = false; });
  canvas.addEventListener('pointerup', (e) => {
    if (!downAt || Math.hypot(e.clientX - downAt[0], e.clientY - downAt[1]) > 3) {
      if (moved) atPreset = false;
      return;
    }
    const hit = pickAt(e.clientX, e.clientY);
    if (hit) select(hit.superg, hit);
  });
  api.leavePreset = () => { atPreset = false; };  // for scripts: the camera as if orbited there
  api.pickPixel = (px, py) => {  // for scripts: the view pixel's centre in CSS coordinates
    const rect = canvas.getBoundingClientRect(), v = views[state.view];
    return { x: rect.left + (px + 0.5) * rect.width / v.width, y: rect.top + (py + 0.5) * rect.height / v.height };
  };

  // Regrouping.
  function regroup(tau) {
    const t0 = performance.now();
    const r = regroupParts(graph, tau);
    state.partOf = r.part;
    state.numParts = r.numParts;
    state.tauHier = tau;
    if (state.selection) state.selection.part = state.partOf[state.selection.superg];
    $('tau-label').textContent = `tau_Hier ${tau.toFixed(2)}: ${r.numParts} parts (${(performance.now() - t0).toFixed(1)} ms)`;
    recolor();
    return { tau, parts: r.numParts, part: Array.from(r.part) };
  }
  api.regroup = regroup;

  // Export.
  function exportSelection() {
    const chosen = selectedSuperGs();
    if (!chosen) throw new Error('nothing is selected');
    const keep = new Uint8Array(N);
    for (let i = 0; i < N; ++i) keep[i] = chosen[ply.superg[i]];
    return plyOfSubset(ply, keep);
  }
  api.exportSelection = () => {
    const bytes = exportSelection();
    const text = new TextDecoder().decode(bytes.subarray(0, 2048));
    return { bytes: bytes.length, gaussians: Number(/element vertex (\d+)/.exec(text)[1]) };
  };

  // The panel.
  $('view').innerHTML = views.map((v, k) => `<option value="${k}">${v.name}</option>`).join('');
  $('view').onchange = () => setView(Number($('view').value));
  $('color').value = state.color;
  $('color').onchange = () => { state.color = $('color').value; recolor(); };
  for (const r of document.querySelectorAll('input[name=show]'))
    r.onchange = () => { state.show = r.value; recolor(); };
  for (const r of document.querySelectorAll('input[name=level]')) {
    r.checked = r.value === state.level;
    r.onchange = () => { state.level = r.value; recolor(); };
  }
  $('tau').value = String(state.tauHier);
  $('tau-label').textContent = `tau_Hier ${state.tauHier.toFixed(2)}: ${state.numParts} parts (the run's)`;
  $('tau').oninput = () => regroup(Number($('tau').value));
  $('clear').onclick = () => { state.selection = null; recolor(); };
  $('download').onclick = () => {
    try {
      const bytes = exportSelection();
      const a = document.createElement('a');
      a.href = URL.createObjectURL(new Blob([bytes], { type: 'application/octet-stream' }));
      a.download = state.selection.kind === 'query' ? `${state.selection.text.replace(/\W+/g, '_')}.ply` : 'selection.ply';
      a.click();
    } catch (e) { $('click-result').textContent = e.message; }
  };
  if (m.queries) {
    $('texts').innerHTML = vocabulary.map((t) => `<option value="${t.replace(/"/g, '&quot;')}">`).join('');
    const run = () => {
      try { query($('text').value.trim()); } catch (e) { $('query-result').textContent = e.message; }
    };
    $('text').onchange = run;
    $('text').onkeydown = (e) => { if (e.key === 'Enter') run(); };
    $('go').onclick = run;
  } else {
    $('text').disabled = true;
    $('go').disabled = true;
    $('query-result').textContent = `Text queries are disabled: ${m.queries_disabled}.`;
  }
  window.addEventListener('resize', layout);
  layout();
  setView(Math.min(views.length - 1, Number(params.get('view') || 0)));
  recolor();
  api.state = 'ready';
  $('status').textContent = `${N} Gaussians, ${S} SuperGs, ${m.instances} instances; rendering`;
  if (params.get('query')) {
    try { query(params.get('query')); } catch (e) { $('query-result').textContent = e.message; }
  }
}

main().catch((e) => { console.error(e); fail(e.message || String(e)); });
