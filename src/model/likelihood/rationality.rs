//! A family's hypotheses whose rationality β differs (a grid with a `rationality`
//! axis), grouped by β ([`RationalitySplit`]) so that each group is one single-β
//! job of the family's kernel. On a grid every β has the same other parameters: the
//! hypotheses are copied for the first β only, and a family keeps what it computed
//! from them without β (`features`' factoring, `idm`'s `a_φ`) for the others.
//!
//! The loop over the groups is `Family::log_likelihoods_by_rationality`, not behind
//! a closure here: a closure's body is a function of its own, which the compiler
//! need not inline into the vector-width dispatch, and then it runs at the baseline
//! width.

use crate::model::human::HumanParams;

/// The hypotheses of one run grouped by β (compared bit for bit): the distinct β and
/// each group's positions in the run, in their order, with one group's hypotheses
/// and log-likelihoods as buffers. It allocates nothing once they have grown.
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
    out: Vec<f64>,
}

/// Where a group's hypotheses are in the run.
#[derive(Debug, Clone, Copy, Default)]
enum Layout {
    /// A grid's: β constant over blocks of `block` hypotheses, the blocks cycling
    /// through the distinct β in order (`block` is the size of the axes after
    /// `rationality`), so group `g` is the `g`-th block of every cycle: found in one
    /// comparison per hypothesis, copied block by block. `same`: every block of a
    /// cycle holds its first block's hypotheses but for β (the other axes a grid
    /// too), so group `g` is group 0 with β_g: checked in the same comparison, with
    /// the whole hypothesis, and only group 0 is copied.
    Blocks { block: usize, same: bool },
    /// Any other order: listed by a counting sort.
    #[default]
    Listed,
}

impl RationalitySplit {
    /// Groups `hypotheses` (a non-empty run) by β.
    pub(in crate::model) fn split(&mut self, hypotheses: &[HumanParams]) {
        self.betas.clear();
        self.layout = match grid_blocks(hypotheses, &mut self.betas) {
            Some((block, same)) => Layout::Blocks { block, same },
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

    /// Group `g`'s hypotheses of `all` (the run, after [`Self::split`]) into `into`.
    fn collect(&self, g: usize, all: &[HumanParams], into: &mut Vec<HumanParams>) {
        into.clear();
        match self.layout {
            // One hypothesis per block (`rationality` the last axis): a stride.
            Layout::Blocks { block: 1, .. } => {
                let d = self.betas.len();
                into.extend(all.chunks_exact(d).map(|c| c[g]))
            }
            Layout::Blocks { block, .. } => {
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

    /// Group `g` of `hypotheses` (after [`Self::split`] of them, the groups taken in
    /// order): whether its hypotheses are group `g − 1`'s but for β, its β, its
    /// hypotheses, and where its log-likelihoods go.
    pub(in crate::model) fn gather(
        &mut self,
        g: usize,
        hypotheses: &[HumanParams],
    ) -> (bool, f64, &[HumanParams], &mut [f64]) {
        let beta = self.betas[g];
        let same = g > 0 && matches!(self.layout, Layout::Blocks { same: true, .. });
        if same {
            // Group g − 1's hypotheses with β_g are group g's, bit for bit.
            for p in &mut self.params {
                p.rationality = beta;
            }
        } else {
            let mut params = std::mem::take(&mut self.params);
            self.collect(g, hypotheses, &mut params);
            self.params = params;
        }
        // A grid's groups are of one size: `out` is zeroed once.
        let n = self.params.len();
        self.out.truncate(n);
        self.out.resize(n, 0.0);
        (same, beta, &self.params, &mut self.out)
    }

    /// Group `g`'s log-likelihoods (after [`Self::gather`] and its kernel) into their
    /// places in `out`.
    pub(in crate::model) fn scatter(&self, g: usize, out: &mut [f64]) {
        match self.layout {
            Layout::Blocks { block: 1, .. } => {
                let d = self.betas.len();
                for (c, &l) in out.chunks_exact_mut(d).zip(&self.out) {
                    c[g] = l;
                }
            }
            Layout::Blocks { block, .. } => {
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

/// If `h`'s β are a grid's (see [`Layout::Blocks`]), its block size and whether its
/// other parameters are a grid's too, with the distinct β of one cycle in `betas`.
fn grid_blocks(h: &[HumanParams], betas: &mut Vec<f64>) -> Option<(usize, bool)> {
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
    let cycle = block * betas.len();
    if h.len() % cycle != 0 {
        return None;
    }
    // Block k of every cycle is its first block with β_k (the first block compared
    // with itself: its β is β_0), in one pass, the usual case; else block k is of β_k.
    if every_block(h, block, betas, is_with_beta) {
        Some((block, true))
    } else {
        every_block(h, block, betas, |p, _, beta| bits(p) == beta).then_some((block, false))
    }
}

/// Whether `each(p, q, β_k)` holds for every hypothesis `p` of block k of every
/// cycle of `h` (blocks of `block`, cycles of `betas.len()` blocks), `q` the one at
/// its place in the cycle's first block.
#[inline(always)]
fn every_block(
    h: &[HumanParams],
    block: usize,
    betas: &[f64],
    each: impl Fn(&HumanParams, &HumanParams, u64) -> bool,
) -> bool {
    let cycles = h.chunks_exact(block * betas.len());
    if block == 1 {
        // `rationality` the last axis: no loop over a block of one.
        return cycles.into_iter().all(|c| {
            c.iter()
                .zip(betas)
                .all(|(p, beta)| each(p, &c[0], beta.to_bits()))
        });
    }
    cycles.into_iter().all(|c| {
        c.chunks_exact(block)
            .zip(betas)
            .all(|(b, beta)| b.iter().zip(c).all(|(p, q)| each(p, q, beta.to_bits())))
    })
}

/// Whether `p` is `q` with β of bits `beta`, bit for bit (a run is of one family).
#[inline(always)]
fn is_with_beta(p: &HumanParams, q: &HumanParams, beta: u64) -> bool {
    let HumanParams {
        family: _,
        desired_velocity,
        desired_headway,
        min_gap,
        time_gap,
        a_max,
        b,
        delta,
        b_max,
        rationality,
    } = *p;
    let differ = |x: f64, y: f64| x.to_bits() ^ y.to_bits();
    (differ(desired_velocity, q.desired_velocity)
        | differ(desired_headway, q.desired_headway)
        | differ(min_gap, q.min_gap)
        | differ(time_gap, q.time_gap)
        | differ(a_max, q.a_max)
        | differ(b, q.b)
        | differ(delta, q.delta)
        | differ(b_max, q.b_max)
        | (rationality.to_bits() ^ beta))
        == 0
}
