//! Treiber's Intelligent Driver Model, the ground-truth car-following law
//! (`docs/model.md` §2.4).
//!
//! This is the world's IDM, kept apart from the robot's (`coax::model::idm`) on
//! purpose: the simulated drivers are the truth the robot's model is measured
//! against, so a change to the model must not move the world with it. The two are
//! meant to compute the same law; a test below holds them together.
//!
//! Reference: M. Treiber, A. Hennecke, D. Helbing, "Congested traffic states in
//! empirical observations and microscopic simulations", Phys. Rev. E 62 (2000);
//! Treiber & Kesting, *Traffic Flow Dynamics* (2013), ch. 11.

use serde::{Deserialize, Serialize};

/// IDM parameters of one driver.
///
/// Requirements (checked by [`IdmParams::check`]): `a_max > 0`, `b > 0`, `v0 > 0`,
/// `delta > 0`, `time_gap ≥ 0`, `min_gap ≥ 0`, `b_max ≥ 0`, all finite.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IdmParams {
    /// Maximum acceleration a_max, m/s².
    pub a_max: f64,
    /// Comfortable deceleration b, m/s².
    pub b: f64,
    /// Desired speed v0, m/s.
    pub v0: f64,
    /// Desired time headway T, s.
    pub time_gap: f64,
    /// Standstill gap s0, m.
    pub min_gap: f64,
    /// Acceleration exponent δ (dimensionless).
    pub delta: f64,
    /// Hardest braking b_max, m/s²: the acceleration is clamped to ≥ −b_max.
    pub b_max: f64,
}

impl Default for IdmParams {
    /// [`IdmParams::PAPER`].
    fn default() -> Self {
        Self::PAPER
    }
}

/// What a driver follows: the bumper-to-bumper gap `g` (m) to the obstacle ahead and
/// the obstacle's speed (m/s). A lane end is a leader with speed 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lead {
    /// Gap g = x_lead − length_lead − x, m.
    pub gap: f64,
    /// Speed of the leader, m/s.
    pub v: f64,
}

impl IdmParams {
    /// The paper's driver (scenario 1's human, and the background of `docs/model.md`
    /// §2.4). Stated here and not taken from `coax::model::IdmParams::PAPER`: the
    /// world's truth must not move when the robot's model defaults do; a test below
    /// checks that the two still hold the same values.
    pub const PAPER: Self = Self {
        a_max: 0.73,
        b: 1.67,
        v0: 25.0,
        time_gap: 1.5,
        min_gap: 2.0,
        delta: 4.0,
        b_max: 9.0,
    };

    /// Refuses non-physical parameters; `Err` names the offending field.
    pub fn check(&self) -> Result<(), &'static str> {
        let finite = [
            self.a_max,
            self.b,
            self.v0,
            self.time_gap,
            self.min_gap,
            self.delta,
            self.b_max,
        ]
        .iter()
        .all(|p| p.is_finite());
        if !finite {
            return Err("IDM parameters must be finite");
        }
        if self.a_max <= 0.0 {
            return Err("a_max");
        }
        if self.b <= 0.0 {
            return Err("b");
        }
        if self.v0 <= 0.0 {
            return Err("v0");
        }
        if self.delta <= 0.0 {
            return Err("delta");
        }
        if self.time_gap < 0.0 {
            return Err("time_gap");
        }
        if self.min_gap < 0.0 {
            return Err("min_gap");
        }
        if self.b_max < 0.0 {
            return Err("b_max");
        }
        Ok(())
    }

    /// Desired gap (m) at speed `v` behind a leader at speed `v_lead`:
    ///
    /// ```text
    /// s* = s0 + max(0, v·T + v·(v − v_lead)/(2·√(a_max·b)))
    /// ```
    pub fn desired_gap(&self, v: f64, v_lead: f64) -> f64 {
        let dynamic = v * self.time_gap + v * (v - v_lead) / (2.0 * (self.a_max * self.b).sqrt());
        self.min_gap + dynamic.max(0.0)
    }

    /// IDM acceleration (m/s²) at speed `v` (m/s):
    ///
    /// ```text
    /// a = a_max·[1 − (v/v0)^δ − (s*/g)²]
    /// no leader: a = a_max·[1 − (v/v0)^δ];   g ≤ 0: a = −b_max;   then a ← max(a, −b_max)
    /// ```
    pub fn acceleration(&self, v: f64, lead: Option<Lead>) -> f64 {
        let free = 1.0 - (v / self.v0).powf(self.delta);
        let a = match lead {
            None => self.a_max * free,
            Some(lead) if lead.gap <= 0.0 => -self.b_max,
            Some(lead) => {
                let ratio = self.desired_gap(v, lead.v) / lead.gap;
                self.a_max * (free - ratio * ratio)
            }
        };
        a.max(-self.b_max)
    }

    /// Equilibrium gap (m) at speed `v` behind a leader of the same speed, where a = 0:
    ///
    /// ```text
    /// s_e(v) = (s0 + v·T) / √(1 − (v/v0)^δ)
    /// ```
    ///
    /// `None` when `v ≥ v0`: a driver at or above its desired speed has no finite
    /// equilibrium gap.
    pub fn equilibrium_gap(&self, v: f64) -> Option<f64> {
        let free = 1.0 - (v / self.v0).powf(self.delta);
        (free > 0.0).then(|| (self.min_gap + v * self.time_gap) / free.sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAPER: IdmParams = IdmParams::PAPER;

    #[test]
    fn on_a_free_road_the_idm_accelerates_by_the_free_term_only() {
        let a = PAPER.acceleration(20.0, None);
        assert!((a - 0.73 * (1.0 - 0.8f64.powi(4))).abs() < 1e-12);
        assert!(PAPER.acceleration(25.0, None).abs() < 1e-12);
        assert!((PAPER.acceleration(0.0, None) - 0.73).abs() < 1e-12);
    }

    #[test]
    fn at_the_equilibrium_gap_the_idm_does_not_accelerate() {
        for v in [5.0, 12.0, 20.0, 24.0] {
            let s_e = (2.0 + 1.5 * v) / (1.0 - (v / 25.0f64).powi(4)).sqrt();
            assert!((PAPER.equilibrium_gap(v).unwrap() - s_e).abs() < 1e-12);
            assert!(PAPER.acceleration(v, Some(Lead { gap: s_e, v })).abs() < 1e-12);
        }
        assert_eq!(PAPER.equilibrium_gap(25.0), None);
    }

    #[test]
    fn closing_in_on_a_slower_leader_brakes_by_treibers_sign() {
        // Treiber: the velocity-difference term enlarges s* when v > v_lead.
        let lead = Lead { gap: 40.0, v: 15.0 };
        let s_star = 2.0 + 20.0 * 1.5 + 20.0 * 5.0 / (2.0 * (0.73f64 * 1.67).sqrt());
        let expected = 0.73 * (1.0 - 0.8f64.powi(4) - (s_star / 40.0).powi(2));
        assert!((PAPER.acceleration(20.0, Some(lead)) - expected).abs() < 1e-12);
        let opening = PAPER.acceleration(20.0, Some(Lead { gap: 40.0, v: 25.0 }));
        assert!(PAPER.acceleration(20.0, Some(lead)) < opening);
        // A leader pulling away never shrinks s* below s0 + 0.
        assert_eq!(PAPER.desired_gap(1.0, 30.0), 2.0);
    }

    #[test]
    fn a_non_positive_gap_brakes_hardest_and_braking_is_clamped() {
        assert_eq!(
            PAPER.acceleration(10.0, Some(Lead { gap: 0.0, v: 10.0 })),
            -9.0
        );
        assert_eq!(
            PAPER.acceleration(30.0, Some(Lead { gap: 0.5, v: 0.0 })),
            -9.0
        );
    }

    #[test]
    fn check_names_the_bad_parameter() {
        let bad = IdmParams { b: 0.0, ..PAPER };
        assert_eq!(bad.check(), Err("b"));
        assert_eq!(PAPER.check(), Ok(()));
    }

    /// The robot's model IDM with the same parameters.
    fn model(p: &IdmParams) -> coax::model::IdmParams {
        coax::model::IdmParams {
            a_max: p.a_max,
            b: p.b,
            v0: p.v0,
            time_gap: p.time_gap,
            min_gap: p.min_gap,
            delta: p.delta,
            b_max: p.b_max,
        }
    }

    #[test]
    fn the_worlds_paper_driver_is_the_models_default() {
        assert_eq!(model(&PAPER), coax::model::IdmParams::PAPER);
    }

    /// Every combination of a few values of each parameter, all valid.
    fn parameter_grid() -> Vec<IdmParams> {
        let vary = |grid: Vec<IdmParams>, set: fn(&mut IdmParams, f64), values: &[f64]| {
            grid.iter()
                .flat_map(|p| {
                    values.iter().map(move |&x| {
                        let mut q = *p;
                        set(&mut q, x);
                        q
                    })
                })
                .collect::<Vec<_>>()
        };
        let grid = vec![PAPER];
        let grid = vary(grid, |p, x| p.a_max = x, &[0.3, 0.73, 1.5]);
        let grid = vary(grid, |p, x| p.b = x, &[0.8, 1.67, 3.0]);
        let grid = vary(grid, |p, x| p.v0 = x, &[8.0, 25.0, 33.0]);
        let grid = vary(grid, |p, x| p.time_gap = x, &[0.0, 1.5, 2.4]);
        let grid = vary(grid, |p, x| p.min_gap = x, &[0.0, 2.0, 4.5]);
        let grid = vary(grid, |p, x| p.delta = x, &[1.0, 2.5, 4.0, 6.0]);
        vary(grid, |p, x| p.b_max = x, &[0.0, 4.0, 9.0])
    }

    #[test]
    fn the_world_idm_and_the_robots_model_idm_agree_on_a_grid_of_states_and_parameters() {
        // The one difference is the free term for δ = 4, which the model computes by
        // two squarings instead of `powf` (a couple of ulp); for every other δ the
        // arithmetic is the same, bit for bit.
        let speeds = [0.0, 0.4, 5.0, 12.0, 19.9, 25.0, 31.0, 45.0];
        let gaps = [-1.0, 0.0, 0.05, 0.5, 2.0, 7.5, 20.0, 45.0, 120.0, 1e4];
        let closing = [-12.0, -2.0, 0.0, 0.5, 4.0, 15.0]; // v − v_lead, m/s
        let grid = parameter_grid();
        assert_eq!(grid.len(), 3usize.pow(6) * 4);
        let mut compared = 0;
        for world in grid {
            assert_eq!(world.check(), Ok(()));
            let model = model(&world);
            for v in speeds {
                let leads = gaps.iter().flat_map(|&gap| {
                    closing
                        .iter()
                        .map(move |&dv| (gap, v - dv))
                        .filter(|&(_, v_lead)| v_lead >= 0.0)
                });
                for lead in std::iter::once(None).chain(leads.map(Some)) {
                    let ours = world.acceleration(v, lead.map(|(gap, v)| Lead { gap, v }));
                    let theirs = model.acceleration(v, lead);
                    let at = (world, v, lead);
                    if world.delta == 4.0 {
                        assert!((ours - theirs).abs() <= 1e-12, "{at:?}: {ours} vs {theirs}");
                    } else {
                        assert_eq!(
                            ours.to_bits(),
                            theirs.to_bits(),
                            "{at:?}: {ours} vs {theirs}"
                        );
                    }
                    compared += 1;
                }
            }
        }
        assert!(compared > 100_000, "{compared} comparisons");
    }
}
