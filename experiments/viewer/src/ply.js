// The scene's 3DGS PLY (binary little-endian, float properties, as `supergseg` writes it): the
// per-Gaussian values the page needs, and the export of a subset as a PLY of the same layout.

export function parsePly(bytes) {
  const head = new TextDecoder().decode(bytes.subarray(0, Math.min(bytes.length, 4096)));
  const end = head.indexOf('end_header\n');
  if (!head.startsWith('ply\n') || end < 0) throw new Error('data/scene.ply.js: not a PLY file');
  const lines = head.slice(0, end).split('\n');
  if (!lines.includes('format binary_little_endian 1.0'))
    throw new Error('data/scene.ply.js: not a binary little-endian PLY');
  let count = 0;
  const props = [];
  for (const l of lines) {
    const w = l.trim().split(/\s+/);
    if (w[0] === 'element' && w[1] === 'vertex') count = Number(w[2]);
    if (w[0] === 'property') {
      if (w[1] !== 'float') throw new Error(`data/scene.ply.js: property ${w[2]} is not float`);
      props.push(w[2]);
    }
  }
  const offset = end + 'end_header\n'.length;
  const stride = props.length * 4;
  if (bytes.length < offset + count * stride) throw new Error('data/scene.ply.js: truncated');
  const body = bytes.buffer.slice(bytes.byteOffset + offset, bytes.byteOffset + offset + count * stride);
  const f = new Float32Array(body);
  const column = (name) => {
    const k = props.indexOf(name);
    if (k < 0) throw new Error(`data/scene.ply.js: no property ${name}`);
    const out = new Float32Array(count);
    for (let i = 0; i < count; ++i) out[i] = f[i * props.length + k];
    return out;
  };
  const ints = (name) => Int32Array.from(column(name));
  return {
    count, bytes, header: new TextDecoder().decode(bytes.subarray(0, offset)), offset, stride,
    x: column('x'), y: column('y'), z: column('z'),
    dc: [column('f_dc_0'), column('f_dc_1'), column('f_dc_2')],
    opacity: column('opacity'),
    scale: [column('scale_0'), column('scale_1'), column('scale_2')],
    rot: [column('rot_0'), column('rot_1'), column('rot_2'), column('rot_3')],
    superg: ints('superg'),
  };
}

// The Gaussians with keep[i] as a PLY of the scene's layout (its superg, instance and part ids are
// those of the run, not of a regrouping in the page).
export function plyOfSubset(ply, keep) {
  let n = 0;
  for (let i = 0; i < ply.count; ++i) if (keep[i]) ++n;
  const header = ply.header.replace(/element vertex \d+/, `element vertex ${n}`);
  const head = new TextEncoder().encode(header);
  const out = new Uint8Array(head.length + n * ply.stride);
  out.set(head, 0);
  let o = head.length;
  for (let i = 0; i < ply.count; ++i)
    if (keep[i]) {
      out.set(ply.bytes.subarray(ply.offset + i * ply.stride, ply.offset + (i + 1) * ply.stride), o);
      o += ply.stride;
    }
  return out;
}
