// The SuperG under a pixel, by `supergseg click`'s rule: the SuperG whose Gaussians have the largest
// summed blend weight (alpha T) there. At a test view's camera the page reads the pick buffer
// `supergseg view` rendered with the C++ rasterizer (the same SuperG as `click`); elsewhere it
// blends the scene PLY's Gaussians along the pixel's ray with the rasterizer's rules (EWA splat
// with the 0.3 px low-pass, alpha >= 1/255, clamped at 0.99, front to back until T < 1e-4). The
// PLY is decoded at one view, so away from the test views the pick approximates the rasterizer's.

const C0 = 0.28209479177387814;

// cam: { R (row-major 3x3, world to camera, OpenCV axes), t, fx, fy, cx, cy, width, height }.
export function pickAlongRay(ply, cam, px, py, numSuperg) {
  const { R, t } = cam;
  const hits = [];
  const limX = 1.3 * 0.5 * cam.width / cam.fx, limY = 1.3 * 0.5 * cam.height / cam.fy;
  const u0 = px + 0.5, v0 = py + 0.5;
  for (let i = 0; i < ply.count; ++i) {
    const X = ply.x[i], Y = ply.y[i], Z = ply.z[i];
    const cx = R[0] * X + R[1] * Y + R[2] * Z + t[0];
    const cy = R[3] * X + R[4] * Y + R[5] * Z + t[1];
    const z = R[6] * X + R[7] * Y + R[8] * Z + t[2];
    if (!(z > 0.2)) continue;
    const u = cam.fx * cx / z + cam.cx, v = cam.fy * cy / z + cam.cy;
    const du = u0 - u, dv = v0 - v;
    const s0 = Math.exp(ply.scale[0][i]), s1 = Math.exp(ply.scale[1][i]), s2 = Math.exp(ply.scale[2][i]);
    const smax = Math.max(s0, s1, s2) * 3 * Math.max(cam.fx, cam.fy) / z + 3;
    if (Math.abs(du) > smax || Math.abs(dv) > smax) continue;
    let qw = ply.rot[0][i], qx = ply.rot[1][i], qy = ply.rot[2][i], qz = ply.rot[3][i];
    const qn = Math.hypot(qw, qx, qy, qz);
    if (!(qn > 0)) continue;
    qw /= qn; qx /= qn; qy /= qn; qz /= qn;
    const Rq = [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy),
      2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx),
      2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)];
    const s = [s0, s1, s2];
    const M = Rq.map((r, k) => r * s[k % 3]);
    const Sigma = new Array(9);
    for (let r = 0; r < 3; ++r)
      for (let k = 0; k < 3; ++k)
        Sigma[3 * r + k] = M[3 * r] * M[3 * k] + M[3 * r + 1] * M[3 * k + 1] + M[3 * r + 2] * M[3 * k + 2];
    const tx = Math.min(Math.max(cx / z, -limX), limX) * z, ty = Math.min(Math.max(cy / z, -limY), limY) * z;
    const J = [cam.fx / z, 0, -cam.fx * tx / (z * z), 0, cam.fy / z, -cam.fy * ty / (z * z)];
    const T = new Array(6);
    for (let r = 0; r < 2; ++r)
      for (let k = 0; k < 3; ++k) T[3 * r + k] = J[3 * r] * R[k] + J[3 * r + 1] * R[3 + k] + J[3 * r + 2] * R[6 + k];
    const cov = [0, 0, 0, 0];
    for (let r = 0; r < 2; ++r)
      for (let k = 0; k < 2; ++k) {
        let sum = 0;
        for (let p = 0; p < 3; ++p)
          for (let n = 0; n < 3; ++n) sum += T[3 * r + p] * Sigma[3 * p + n] * T[3 * k + n];
        cov[2 * r + k] = sum;
      }
    const a = cov[0] + 0.3, b = 0.5 * (cov[1] + cov[2]), c = cov[3] + 0.3;
    const det = a * c - b * b;
    if (!(det > 0)) continue;
    const power = -0.5 * (c * du * du - 2 * b * du * dv + a * dv * dv) / det;
    if (power > 0) continue;
    const opacity = 1 / (1 + Math.exp(-ply.opacity[i]));
    const alpha = Math.min(0.99, opacity * Math.exp(power));
    if (alpha < 1 / 255) continue;
    hits.push([z, alpha, ply.superg[i]]);
  }
  hits.sort((p, q) => p[0] - q[0]);
  const weight = new Float64Array(numSuperg);
  let T = 1;
  for (const [, alpha, sg] of hits) {
    const next = T * (1 - alpha);
    if (next < 1e-4) break;
    weight[sg] += alpha * T;
    T = next;
  }
  let best = -1;
  for (let j = 0; j < numSuperg; ++j) if (weight[j] > 0 && (best < 0 || weight[j] > weight[best])) best = j;
  return best;
}

export { C0 };
