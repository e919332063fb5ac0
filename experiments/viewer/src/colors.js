// Colours: the ids' palette of core/visualize.cc (IdColor), so the page and the PNGs of
// `supergseg` agree, and a ramp for relevance.

export function idColor(id) {
  if (id < 0) return [0, 0, 0];
  const h = ((0.13 + id * 0.6180339887498949) % 1.0) * 6.0;
  const s = 0.55 + 0.35 * ((id * 7) % 3) / 2.0, v = 0.95 - 0.25 * ((id * 5) % 2);
  const c = v * s, x = c * (1 - Math.abs((h % 2.0) - 1)), m = v - c;
  let r = 0, g = 0, b = 0;
  switch (Math.floor(h)) {
    case 0: r = c; g = x; break;
    case 1: r = x; g = c; break;
    case 2: g = c; b = x; break;
    case 3: g = x; b = c; break;
    case 4: r = x; b = c; break;
    default: r = c; b = x; break;
  }
  return [r + m, g + m, b + m];
}

// Dark blue (0) through green to yellow (1).
export function ramp(t) {
  t = Math.min(1, Math.max(0, t));
  return [Math.min(1, 2 * t * t), 0.15 + 0.8 * t, 0.5 * (1 - t) + 0.1];
}
