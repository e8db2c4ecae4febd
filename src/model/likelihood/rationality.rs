//! A family's hypotheses whose rationality β differs (a grid with a `rationality`
//! axis), grouped by β ([`RationalitySplit`]): a family without a mixed-β path of
//! its own scores each group as one single-β kernel call.

use crate::model::human::HumanParams;

/// The hypotheses of one run grouped by β (compared bit for bit): the distinct β and
/// each group's positions in the run, in their order, with one group's hypotheses,
/// values and log-likelihoods as buffers. It allocates nothing once they have grown.
#[derive(Debug, Clone, Default)]
pub(in crate::model) struct RationalitySplit {
    pub(in crate::model) betas: Vec<f64>,
    layout: Layout,
    /// With [`Layout::Listed`]: group `g`'s positions are `order[starts[g]..starts[g + 1]]`.
    starts: Vec<u32>,
    order: Vec<u32>,
    /// With [`Layout::Listed`], while listing: each hypothesis's group.
    of: Vec<u32>,
    params: Vec<HumanParams>,
    values: Vec<f64>,
    out: Vec<f64>,
}

/// Where a group's hypotheses are in the run.
#[derive(Debug, Clone, Copy, Default)]
enum Layout {
    /// A grid's: β constant over blocks of `block` hypotheses, the blocks cycling
    /// through the distinct β in order (`block` is the size of the axes after
    /// `rationality`), so group `g` is the `g`-th block of every cycle: found in one
    /// comparison per hypothesis, copied block by block.
    Blocks { block: usize },
    /// Any other order: listed by a counting sort.
    #[default]
    Listed,
}

impl RationalitySplit {
    /// Groups `hypotheses` (a non-empty run) by β.
    pub(in crate::model) fn split(&mut self, hypotheses: &[HumanParams]) {
        self.betas.clear();
        self.layout = match grid_blocks(hypotheses, &mut self.betas) {
            Some(block) => Layout::Blocks { block },
            None => {
                self.list(hypotheses);
                Layout::Listed
            }
        };
    }

    /// `betas` in order of first appearance and each group's positions, by a
    /// counting sort: O(|Φ| × groups) to find each hypothesis's group.
    fn list(&mut self, hypotheses: &[HumanParams]) {
        self.betas.clear();
        self.of.clear();
        for p in hypotheses {
            let bits = p.rationality.to_bits();
            let g = match self.betas.iter().position(|b| b.to_bits() == bits) {
                Some(g) => g,
                None => {
                    self.betas.push(p.rationality);
                    self.betas.len() - 1
                }
            };
            self.of.push(g as u32);
        }
        self.starts.clear();
        self.starts.resize(self.betas.len() + 1, 0);
        for &g in &self.of {
            self.starts[g as usize + 1] += 1;
        }
        for g in 0..self.betas.len() {
            self.starts[g + 1] += self.starts[g];
        }
        // `starts[g]` serves as group g's cursor while the positions are placed, and
        // then stands at its end, the next group's start: shifted back by one after.
        self.order.clear();
        self.order.resize(self.of.len(), 0);
        for (i, &g) in self.of.iter().enumerate() {
            let next = &mut self.starts[g as usize];
            self.order[*next as usize] = i as u32;
            *next += 1;
        }
        for g in (1..self.starts.len()).rev() {
            self.starts[g] = self.starts[g - 1];
        }
        self.starts[0] = 0;
    }

    /// Group `g`'s entries of `all` (one per hypothesis of the run, after
    /// [`Self::split`]) into `into`.
    fn collect<T: Copy>(&self, g: usize, all: &[T], into: &mut Vec<T>) {
        into.clear();
        match self.layout {
            // One hypothesis per block (`rationality` the last axis): a stride.
            Layout::Blocks { block: 1 } => {
                let d = self.betas.len();
                into.extend((g..all.len()).step_by(d).map(|i| all[i]))
            }
            Layout::Blocks { block } => {
                let cycle = block * self.betas.len();
                for c in all.chunks_exact(cycle) {
                    into.extend_from_slice(&c[g * block..][..block]);
                }
            }
            Layout::Listed => {
                let at = &self.order[self.starts[g] as usize..self.starts[g + 1] as usize];
                into.extend(at.iter().map(|&i| all[i as usize]));
            }
        }
    }

    /// Group `g` of `hypotheses` (after [`Self::split`] of them): its β, its
    /// hypotheses, and where its log-likelihoods go.
    pub(in crate::model) fn gather(
        &mut self,
        g: usize,
        hypotheses: &[HumanParams],
    ) -> (f64, &[HumanParams], &mut [f64]) {
        let mut params = std::mem::take(&mut self.params);
        self.collect(g, hypotheses, &mut params);
        self.params = params;
        // A grid's groups are of one size: `out` is zeroed once.
        let n = self.params.len();
        self.out.truncate(n);
        self.out.resize(n, 0.0);
        (self.betas[g], &self.params, &mut self.out)
    }

    /// Group `g`'s entries of `values` (one per hypothesis of the run, after
    /// [`Self::split`]), and where its log-likelihoods go.
    pub(in crate::model) fn gather_values(
        &mut self,
        g: usize,
        values: &[f64],
    ) -> (&[f64], &mut [f64]) {
        let mut mine = std::mem::take(&mut self.values);
        self.collect(g, values, &mut mine);
        self.values = mine;
        self.out.truncate(self.values.len());
        self.out.resize(self.values.len(), 0.0);
        (&self.values, &mut self.out)
    }

    /// Group `g`'s log-likelihoods (after [`Self::gather`] or [`Self::gather_values`]
    /// and its kernel) into their places in `out`.
    pub(in crate::model) fn scatter(&self, g: usize, out: &mut [f64]) {
        match self.layout {
            Layout::Blocks { block: 1 } => {
                let d = self.betas.len();
                for (i, &l) in (g..out.len()).step_by(d).zip(&self.out) {
                    out[i] = l;
                }
            }
            Layout::Blocks { block } => {
                let cycle = block * self.betas.len();
                for (c, mine) in out
                    .chunks_exact_mut(cycle)
                    .zip(self.out.chunks_exact(block))
                {
                    c[g * block..][..block].copy_from_slice(mine);
                }
            }
            Layout::Listed => {
                let at = &self.order[self.starts[g] as usize..self.starts[g + 1] as usize];
                for (&i, &l) in at.iter().zip(&self.out) {
                    out[i as usize] = l;
                }
            }
        }
    }
}

/// If `h`'s β are a grid's (see [`Layout::Blocks`]), its block size, with the
/// distinct β of one cycle in `betas`.
fn grid_blocks(h: &[HumanParams], betas: &mut Vec<f64>) -> Option<usize> {
    let bits = |p: &HumanParams| p.rationality.to_bits();
    let first = bits(h.first()?);
    let block = h.iter().take_while(|p| bits(p) == first).count();
    if h.len() % block != 0 {
        return None;
    }
    // One cycle: the blocks until the first β comes back, each of a new β (else
    // the run is listed, so that a β's hypotheses stay one job).
    for (i, b) in h.chunks_exact(block).enumerate() {
        let beta = bits(&b[0]);
        if i > 0 && beta == first {
            break;
        }
        if betas.iter().any(|b| b.to_bits() == beta) {
            return None;
        }
        betas.push(b[0].rationality);
    }
    // Hypothesis by hypothesis: β of block k of the cycle.
    let (mut k, mut in_block) = (0, 0);
    for p in h {
        if bits(p) != betas[k].to_bits() {
            return None;
        }
        in_block += 1;
        if in_block == block {
            in_block = 0;
            k = if k + 1 == betas.len() { 0 } else { k + 1 };
        }
    }
    // A whole number of cycles.
    (k == 0).then_some(block)
}
