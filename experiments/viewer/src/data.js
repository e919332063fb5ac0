// Loads the page's data/: the manifest data/viewer.js, then one script per array (a page opened
// from disk may run its folder's scripts but not fetch files). Every failure becomes a message a
// person can act on: which file, and what is wrong with it.

const FORMAT = 'supergseg-viewer';
const VERSION = 1;

// The data scripts call SG.manifest(...) and SG.file(...); they are collected here.
const received = { manifest: null, files: new Map() };
window.SG = {
  manifest(m) { received.manifest = m; },
  file(header, base64) { received.files.set(header.name, { header, base64 }); },
};

function loadScript(src) {
  return new Promise((resolve, reject) => {
    const s = document.createElement('script');
    s.src = src;
    s.onload = resolve;
    s.onerror = () => reject(new Error(`${src} is missing or unreadable: the folder is incomplete ` +
      '(write it again with `supergseg view --run RUN --out DIR`)'));
    document.head.appendChild(s);
  });
}

export function fnv1a(bytes) {
  let h = 0x811c9dc5;
  for (let i = 0; i < bytes.length; ++i) h = Math.imul(h ^ bytes[i], 16777619) >>> 0;
  return h.toString(16).padStart(8, '0');
}

function decodeBase64(s) {
  const bin = atob(s);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; ++i) out[i] = bin.charCodeAt(i);
  return out;
}

// IEEE half to float.
export function halfToFloat(h) {
  const s = h & 0x8000 ? -1 : 1, e = (h >> 10) & 31, f = h & 1023;
  if (e === 0) return s * f * 2 ** -24;
  if (e === 31) return f ? NaN : s * Infinity;
  return s * (1 + f / 1024) * 2 ** (e - 15);
}

function typed(name, info, bytes) {
  const count = info.shape.reduce((a, b) => a * b, 1);
  const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.length);
  switch (info.dtype) {
    case 'ply': return bytes;
    case 'int32': return new Int32Array(buffer, 0, count);
    case 'float32': return new Float32Array(buffer, 0, count);
    case 'float16': {
      const h = new Uint16Array(buffer, 0, count), f = new Float32Array(count);
      for (let i = 0; i < count; ++i) f[i] = halfToFloat(h[i]);
      return f;
    }
    default: throw new Error(`data/viewer.js: ${name} has the unknown type ${info.dtype}`);
  }
}

// Resolves to { manifest, arrays: Map name -> typed array }.
export async function loadData(onProgress) {
  await loadScript('data/viewer.js');
  const m = received.manifest;
  if (!m || m.format !== FORMAT)
    throw new Error('data/viewer.js is not a supergseg viewer manifest (a foreign file?)');
  if (m.version !== VERSION)
    throw new Error(`data/viewer.js has format version ${m.version}; this page reads version ` +
      `${VERSION}: write the folder again with this build's \`supergseg view\``);
  const names = Object.keys(m.files);
  let done = 0;
  await Promise.all(names.map((n) => loadScript(`data/${n}.js`).then(() => onProgress?.(++done, names.length))));
  const arrays = new Map();
  for (const name of names) {
    const entry = received.files.get(name);
    if (!entry) throw new Error(`data/${name}.js does not hold ${name} (a foreign file?)`);
    if (entry.header.run !== m.run)
      throw new Error(`data/${name}.js belongs to another page (run ${entry.header.run}, this page ` +
        `is ${m.run}): the folder mixes two \`supergseg view\` outputs`);
    const bytes = decodeBase64(entry.base64);
    const info = m.files[name];
    if (bytes.length !== info.bytes || fnv1a(bytes) !== info.fnv1a)
      throw new Error(`data/${name}.js is damaged: ${bytes.length} bytes with checksum ` +
        `${fnv1a(bytes)}, the manifest expects ${info.bytes} bytes with ${info.fnv1a}`);
    arrays.set(name, typed(name, info, bytes));
    entry.base64 = null;
  }
  return { manifest: m, arrays };
}
