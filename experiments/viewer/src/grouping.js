// Regroups the parts of each instance at another tau_Hier, as GroupSuperGs does
// (core/model/superg_set.cc) on the graph edges `supergseg view` stored: single linkage joins the
// edges whose hierarchical cosine is > tau; mean linkage merges the adjacent pair of groups whose
// anchor-weighted mean features have the highest cosine while it is > tau (ties: lower ids).

function cosineRows(f, dim, a, b) {
  let s = 0;
  for (let c = 0; c < dim; ++c) s += f[a * dim + c] * f[b * dim + c];
  return Math.fround(s);
}

class UnionFind {
  constructor(n) { this.p = Int32Array.from({ length: n }, (_, i) => i); }
  find(a) { while (this.p[a] !== a) { this.p[a] = this.p[this.p[a]]; a = this.p[a]; } return a; }
  join(a, b) { a = this.find(a); b = this.find(b); if (a !== b) this.p[Math.max(a, b)] = Math.min(a, b); }
}

// Max-heap of candidates ordered as MeanLinkage's priority queue.
class Heap {
  constructor() { this.h = []; }
  static less(x, y) { return x.cos !== y.cos ? x.cos < y.cos : (y.a !== x.a ? y.a < x.a : y.b < x.b); }
  push(v) {
    const h = this.h; h.push(v);
    for (let i = h.length - 1; i > 0;) {
      const p = (i - 1) >> 1;
      if (!Heap.less(h[p], h[i])) break;
      [h[p], h[i]] = [h[i], h[p]]; i = p;
    }
  }
  pop() {
    const h = this.h, top = h[0], last = h.pop();
    if (h.length) {
      h[0] = last;
      for (let i = 0; ;) {
        const l = 2 * i + 1, r = l + 1;
        let m = i;
        if (l < h.length && Heap.less(h[m], h[l])) m = l;
        if (r < h.length && Heap.less(h[m], h[r])) m = r;
        if (m === i) break;
        [h[m], h[i]] = [h[i], h[m]]; i = m;
      }
    }
    return top;
  }
  get size() { return this.h.length; }
}

function labelsOf(sets, n) {
  const label = new Int32Array(n), number = new Int32Array(n).fill(-1);
  let next = 0;
  for (let a = 0; a < n; ++a) {
    const root = sets.find(a);
    if (number[root] < 0) number[root] = next++;
    label[a] = number[root];
  }
  return label;
}

function meanLinkage(members, edges, f, dim, anchors, tau) {
  const n = members.length;
  const sum = new Float64Array(n * dim);
  for (let a = 0; a < n; ++a)
    for (let c = 0; c < dim; ++c) sum[a * dim + c] = anchors[members[a]] * f[members[a] * dim + c];
  const adjacent = Array.from({ length: n }, () => new Set());
  for (const [a, b] of edges) { adjacent[a].add(b); adjacent[b].add(a); }
  const version = new Int32Array(n);
  const sets = new UnionFind(n);
  const cosine = (a, b) => {
    let d = 0, na = 0, nb = 0;
    for (let c = 0; c < dim; ++c) {
      const x = sum[a * dim + c], y = sum[b * dim + c];
      d += x * y; na += x * x; nb += y * y;
    }
    return d / Math.max(Math.sqrt(na) * Math.sqrt(nb), 1e-300);
  };
  const queue = new Heap();
  for (let a = 0; a < n; ++a)
    for (const b of adjacent[a]) if (a < b) queue.push({ cos: cosine(a, b), a, b, va: 0, vb: 0 });
  while (queue.size) {
    const c = queue.pop();
    if (c.cos <= tau) break;
    if (version[c.a] !== c.va || version[c.b] !== c.vb) continue;
    for (let k = 0; k < dim; ++k) sum[c.a * dim + k] += sum[c.b * dim + k];
    sets.join(c.a, c.b);
    ++version[c.a];
    version[c.b] = -1;
    adjacent[c.a].delete(c.b);
    for (const x of adjacent[c.b]) {
      if (x === c.a) continue;
      adjacent[x].delete(c.b); adjacent[x].add(c.a); adjacent[c.a].add(x);
    }
    adjacent[c.b].clear();
    for (const x of adjacent[c.a]) {
      const lo = Math.min(c.a, x), hi = Math.max(c.a, x);
      queue.push({ cos: cosine(lo, hi), a: lo, b: hi, va: version[lo], vb: version[hi] });
    }
  }
  return labelsOf(sets, n);
}

// part_of_superg at tau_Hier `tau`: { part, numParts }.
export function regroupParts({ instanceOf, numInstances, hierarchical, dim, anchors, partEdges, linkage }, tau) {
  const s = instanceOf.length;
  const members = Array.from({ length: numInstances }, () => []);
  for (let j = 0; j < s; ++j) members[instanceOf[j]].push(j);
  const local = new Int32Array(s);
  for (const m of members) m.forEach((j, a) => { local[j] = a; });
  const edges = Array.from({ length: numInstances }, () => []);
  for (let e = 0; e < partEdges.length; e += 2) {
    const a = partEdges[e], b = partEdges[e + 1];
    edges[instanceOf[a]].push([local[a], local[b]]);
  }
  const part = new Int32Array(s);
  let numParts = 0;
  for (let i = 0; i < numInstances; ++i) {
    const m = members[i];
    let labels;
    if (linkage === 'mean') {
      labels = meanLinkage(m, edges[i], hierarchical, dim, anchors, tau);
    } else if (linkage === 'single') {
      const sets = new UnionFind(m.length);
      for (const [a, b] of edges[i]) if (cosineRows(hierarchical, dim, m[a], m[b]) > tau) sets.join(a, b);
      labels = labelsOf(sets, m.length);
    } else {
      throw new Error(`query.grouping_linkage '${linkage}' is not known to this page`);
    }
    let most = 0;
    m.forEach((j, a) => { part[j] = numParts + labels[a]; most = Math.max(most, labels[a] + 1); });
    numParts += most;
  }
  return { part, numParts };
}
