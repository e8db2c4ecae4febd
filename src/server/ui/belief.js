// The hypotheses behind a belief vector and what the charts read from it:
// per-parameter marginals, their quantiles, per-model mass, the 2-D grid.

// The session's hypotheses in belief order: the server's `hypotheses` when the
// view has them, else derived from the config as the server builds them — each
// model family in turn (model-major), and inside one the parameters' grids'
// Cartesian product, row-major with the first parameter varying slowest.
export function hypothesesOf(view) {
  if (Array.isArray(view.hypotheses) && view.hypotheses.length === view.belief.length) {
    return view.hypotheses;
  }
  const config = view.config;
  const models = [].concat(config.human?.model ?? "features");
  const grids = config.parameters.map((p) => ({ name: p.name, values: gridValues(p) }));
  const points = [];
  const walk = (k, values) => {
    if (k === grids.length) {
      points.push(values);
      return;
    }
    for (const v of grids[k].values) walk(k + 1, { ...values, [grids[k].name]: v });
  };
  walk(0, {});
  return models.flatMap((model) => points.map((values) => ({ model, values })));
}

export function gridValues(p) {
  if (p.count <= 1) return [p.min];
  return Array.from({ length: p.count }, (_, k) => p.min + (k * (p.max - p.min)) / (p.count - 1));
}

// Shape of a session's belief for the charts.
export class Layout {
  constructor(view) {
    this.hypotheses = hypothesesOf(view);
    this.parameters = view.config.parameters.map((p) => p.name);
    this.models = [...new Set(this.hypotheses.map((h) => h.model))];
    // Each parameter's distinct values, ascending, and each hypothesis' index in them.
    this.axes = this.parameters.map((name) => {
      const values = [...new Set(this.hypotheses.map((h) => h.values[name]))].sort((a, b) => a - b);
      const index = new Map(values.map((v, i) => [v, i]));
      return { name, values, of: this.hypotheses.map((h) => index.get(h.values[name])) };
    });
    this.modelOf = this.hypotheses.map((h) => this.models.indexOf(h.model));
  }

  // The marginal of parameter `k` (summed over models and the other parameter).
  marginal(belief, k) {
    const axis = this.axes[k];
    const mass = new Array(axis.values.length).fill(0);
    belief.forEach((b, i) => {
      mass[axis.of[i]] += b;
    });
    return mass;
  }

  // The joint marginal of the two parameters, rows = first parameter.
  joint(belief) {
    const [a, b] = this.axes;
    const grid = a.values.map(() => new Array(b.values.length).fill(0));
    belief.forEach((p, i) => {
      grid[a.of[i]][b.of[i]] += p;
    });
    return grid;
  }
}

// The value below which a mass `q` of the marginal lies (the grid value where the
// cumulative mass first reaches q).
export function quantile(values, mass, q) {
  const total = mass.reduce((s, m) => s + m, 0) || 1;
  let cumulative = 0;
  for (let i = 0; i < values.length; i++) {
    cumulative += mass[i] / total;
    if (cumulative >= q - 1e-12) return values[i];
  }
  return values[values.length - 1];
}
