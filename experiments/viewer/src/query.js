// Text queries as `supergseg query` answers them (experiments/pipeline/query.cc): LERF's relevance
// per SuperG, then query.selection's instance group. Float32 arithmetic (Math.fround) where the C++
// computes in float, so that both pick the same group.

const f32 = Math.fround;

function dot(language, dim, row, v) {
  let sum = 0;
  for (let c = 0; c < dim; ++c) sum += language[row * dim + c] * v[c];
  return f32(sum);
}

// Per negative, every SuperG's cosine with it: they do not depend on the query.
export function negativeCosines(language, dim, negatives) {
  const s = language.length / dim;
  return negatives.map((n) => Float32Array.from({ length: s }, (_, j) => dot(language, dim, j, n)));
}

// min over the negatives of 1 / (1 + exp(t (cos_neg - cos_query))); the cosine without negatives.
// `negatives` holds negativeCosines(...).
export function relevance(language, dim, query, negatives, temperature) {
  const s = language.length / dim;
  const out = new Float32Array(s);
  for (let j = 0; j < s; ++j) {
    const positive = dot(language, dim, j, query);
    if (negatives.length === 0) { out[j] = positive; continue; }
    let worst = 1;
    for (const n of negatives)
      worst = Math.min(worst, f32(1 / f32(1 + f32(Math.exp(f32(temperature * f32(n[j] - positive)))))));
    out[j] = worst;
  }
  return out;
}

// The instance group of highest support-weighted mean relevance, with a prior of prior_support
// median-support SuperGs at 0.5 (query.selection: instance).
function mostRelevantInstance(instanceOf, numInstances, rel, support, priorSupport) {
  let weight = Float32Array.from(support);
  const sorted = Float32Array.from(weight).sort();
  let median = sorted[Math.floor(sorted.length / 2)];
  if (!(median > 0)) { weight = new Float32Array(rel.length).fill(1); median = 1; }
  const prior = priorSupport * median;
  const sum = new Float64Array(numInstances).fill(0.5 * prior);
  const total = new Float64Array(numInstances).fill(prior);
  for (let j = 0; j < rel.length; ++j) {
    sum[instanceOf[j]] += weight[j] * rel[j];
    total[instanceOf[j]] += weight[j];
  }
  let best = 0;
  for (let i = 1; i < numInstances; ++i) if (sum[i] * total[best] > sum[best] * total[i]) best = i;
  return best;
}

// { superg, instance, relevance }: the selected instance group and its most relevant SuperG.
export function selectByRelevance(rel, instanceOf, numInstances, support, options) {
  let superg = -1, instance = -1;
  if (options.selection === 'superg') {
    superg = 0;
    for (let j = 1; j < rel.length; ++j) if (rel[j] > rel[superg]) superg = j;
    instance = instanceOf[superg];
  } else if (options.selection === 'instance') {
    instance = mostRelevantInstance(instanceOf, numInstances, rel, support, options.selection_prior_support);
    for (let j = 0; j < rel.length; ++j)
      if (instanceOf[j] === instance && (superg < 0 || rel[j] > rel[superg])) superg = j;
  } else {
    throw new Error(`query.selection '${options.selection}' is not known to this page`);
  }
  return { superg, instance, relevance: rel[superg] };
}
