//! Lane changes: the human's discretionary choice (MOBIL or the authors' scripted
//! rule), forced merges out of a lane that ends, and the safety test of a lane change
//! commanded for the robot. All changes are instantaneous at a step boundary and are
//! decided on the state after the step's move (see [`crate::world`]).
//!
//! **MOBIL** (A. Kesting, M. Treiber, D. Helbing, "General lane-changing model MOBIL
//! for car-following models", Transp. Res. Rec. 1999, 2007). Driver c in lane l weighs
//! a move to an adjacent lane l' with the IDM accelerations before (a) and after (ã)
//! the move of itself, of its new follower n in l' and of its old follower o in l:
//!
//! ```text
//! safety:     ã_n ≥ −b_safe  and  ã_c ≥ −b_safe  (and both new gaps > 0)
//! incentive:  ã_c − a_c + p·[(ã_n − a_n) + (ã_o − a_o)] > Δa_th − a_bias   (l' = l + 1, inward)
//!                                                          > Δa_th + a_bias   (l' = l − 1, outward)
//! ```
//!
//! with politeness p, threshold Δa_th and a bias a_bias toward the inner lane (Kesting's
//! asymmetric "keep right" rule is a_bias < 0). Only the human changes lanes by choice;
//! background vehicles keep their lane unless it ends. A lane that ends is never a
//! discretionary target, and a driver waits `min_interval` between discretionary
//! changes.
//!
//! **Scripted rule** (the authors' code): move one lane inward when the own speed is
//! below `max_speed` (19 m/s), the gap ahead in the target lane exceeds
//! `min_gap_ahead` (10 m) and the gap behind exceeds `min_gap_behind` (40 m).
//!
//! **Forced merge**: a vehicle in a lane that ends wants out, always; it moves (inward
//! first) as soon as the target gap is safe:
//!
//! ```text
//! gap ahead ≥ s0 + v·T          (its own desired headway at its speed: it cuts in no
//!                                closer than it likes to follow)
//! gap behind ≥ min_gap_behind,  ã_n ≥ −b_safe   (MOBIL's safety criterion)
//! ```
//!
//! The static headway s0 + v·T is used rather than IDM's s*, whose velocity-difference
//! term would let a driver that is a little slower than the target lane accept gaps
//! far below the headway it keeps. No incentive is needed and `min_interval` does not
//! apply.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::idm::Lead;
use crate::road::{follower_among, leader_among, Road};
use crate::vehicle::{Vehicle, VehicleClass, VehicleId};

/// Why a lane change was refused.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum LaneChangeRefused {
    #[error("no vehicle with id {0}")]
    NoSuchVehicle(VehicleId),
    #[error("lane {0} does not exist")]
    NoSuchLane(i32),
    #[error("lane {to} is not next to lane {from}")]
    NotAdjacent { from: i32, to: i32 },
    #[error("lane {0} has ended here")]
    LaneEnded(i32),
    #[error("the target lane overlaps another vehicle")]
    Overlap,
    #[error("gap ahead {gap:.2} m < {min:.2} m")]
    GapAhead { gap: f64, min: f64 },
    #[error("gap behind {gap:.2} m < {min:.2} m")]
    GapBehind { gap: f64, min: f64 },
}

/// Why a lane change happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LaneChangeKind {
    /// Requested from outside (the robot).
    Commanded,
    /// The driver's own choice (MOBIL or the scripted rule).
    Discretionary,
    /// Leaving a lane that ends.
    Forced,
}

/// A lane change that happened at time `t` (s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LaneChange {
    pub t: f64,
    pub id: VehicleId,
    pub class: VehicleClass,
    pub from: i32,
    pub to: i32,
    pub kind: LaneChangeKind,
}

/// Which discretionary model the human uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LaneChangeModelKind {
    /// MOBIL with [`MobilParams`].
    Mobil,
    /// The authors' rule with [`ScriptedParams`].
    Scripted,
    /// The human never changes lanes by choice (forced merges still happen).
    None,
}

/// MOBIL's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MobilParams {
    /// Politeness p (dimensionless, 0 = egoistic, 1 = weighs others' loss like its own).
    /// 0.5 is Kesting et al.'s realistic value.
    pub politeness: f64,
    /// Switching threshold Δa_th, m/s². Kesting et al. use 0.1; the default here is
    /// larger so that the paper's "egocentric" human (who stays in lane unless held
    /// up) does not overtake a robot driving at 20 m/s on its own: at 20 m/s an open
    /// inner lane offers it at most a_max·[1 − (20/25)⁴] = 0.43 m/s², while a robot
    /// that slows down to block it makes it brake by ≈ 1 m/s².
    pub threshold: f64,
    /// Safe braking b_safe, m/s²: no driver involved may have to brake harder.
    pub safe_braking: f64,
    /// Bias toward the inner lane a_bias, m/s² (0 = symmetric MOBIL; negative = keep
    /// to the outer lane, Kesting's European rule).
    pub inner_lane_bias: f64,
}

impl Default for MobilParams {
    fn default() -> Self {
        Self {
            politeness: 0.5,
            threshold: 0.6,
            safe_braking: 4.0,
            inner_lane_bias: 0.0,
        }
    }
}

/// The authors' scripted rule (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScriptedParams {
    /// Change only below this speed, m/s.
    pub max_speed: f64,
    /// Gap ahead in the target lane must exceed this, m.
    pub min_gap_ahead: f64,
    /// Gap behind in the target lane must exceed this, m.
    pub min_gap_behind: f64,
}

impl Default for ScriptedParams {
    fn default() -> Self {
        Self {
            max_speed: 19.0,
            min_gap_ahead: 10.0,
            min_gap_behind: 40.0,
        }
    }
}

/// Forced merges out of a lane that ends (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ForcedMergeParams {
    /// The new follower may have to brake by at most this, m/s².
    pub safe_braking: f64,
    /// Least gap behind the merging vehicle, m.
    pub min_gap_behind: f64,
}

impl Default for ForcedMergeParams {
    fn default() -> Self {
        Self {
            safe_braking: 4.0,
            min_gap_behind: 2.0,
        }
    }
}

/// Every lane-change setting of a world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LaneChangeConfig {
    /// The human's discretionary model.
    pub model: LaneChangeModelKind,
    pub mobil: MobilParams,
    pub scripted: ScriptedParams,
    pub forced: ForcedMergeParams,
    /// Least time between two discretionary changes of one driver, s.
    pub min_interval: f64,
    /// Least gap ahead and behind for a commanded robot lane change, m (the authors'
    /// code: 5 m).
    pub robot_min_gap: f64,
}

impl Default for LaneChangeConfig {
    fn default() -> Self {
        Self {
            model: LaneChangeModelKind::Mobil,
            mobil: MobilParams::default(),
            scripted: ScriptedParams::default(),
            forced: ForcedMergeParams::default(),
            min_interval: 5.0,
            robot_min_gap: 5.0,
        }
    }
}

impl LaneChangeConfig {
    /// Refuses settings that make no sense; `Err` names the field.
    pub fn check(&self) -> Result<(), &'static str> {
        let m = &self.mobil;
        let s = &self.scripted;
        let f = &self.forced;
        let all = [
            m.politeness,
            m.threshold,
            m.safe_braking,
            m.inner_lane_bias,
            s.max_speed,
            s.min_gap_ahead,
            s.min_gap_behind,
            f.safe_braking,
            f.min_gap_behind,
            self.min_interval,
            self.robot_min_gap,
        ];
        if all.iter().any(|p| !p.is_finite()) {
            return Err("lane_change: every number must be finite");
        }
        if m.politeness < 0.0 {
            return Err("lane_change.mobil.politeness");
        }
        if m.safe_braking < 0.0 {
            return Err("lane_change.mobil.safe_braking");
        }
        if f.safe_braking < 0.0 {
            return Err("lane_change.forced.safe_braking");
        }
        if self.min_interval < 0.0 {
            return Err("lane_change.min_interval");
        }
        if self.robot_min_gap < 0.0 {
            return Err("lane_change.robot_min_gap");
        }
        Ok(())
    }
}

/// Whether vehicle `i` would overlap any vehicle of `lane` if it were there.
fn overlaps_in(vehicles: &[Vehicle], i: usize, lane: i32) -> bool {
    let me = &vehicles[i];
    vehicles.iter().enumerate().any(|(j, other)| {
        j != i
            && other.lane == lane
            && (other.x == me.x || (other.x > me.x - me.length && other.x - other.length < me.x))
    })
}

/// The safety test of a commanded change of vehicle `i` to `lane`: the lane exists, is
/// adjacent, has not ended at the vehicle's position, nothing overlaps, and both gaps
/// (ahead, counting a lane end in sight, and behind) are ≥ `min_gap` (m).
pub fn check_commanded(
    road: &Road,
    vehicles: &[Vehicle],
    i: usize,
    lane: i32,
    min_gap: f64,
) -> Result<(), LaneChangeRefused> {
    let me = &vehicles[i];
    if !road.has_lane(lane) {
        return Err(LaneChangeRefused::NoSuchLane(lane));
    }
    if (lane - me.lane).abs() != 1 {
        return Err(LaneChangeRefused::NotAdjacent {
            from: me.lane,
            to: lane,
        });
    }
    if road.end_of(lane).is_some_and(|end| me.x >= end.x_end) {
        return Err(LaneChangeRefused::LaneEnded(lane));
    }
    if overlaps_in(vehicles, i, lane) {
        return Err(LaneChangeRefused::Overlap);
    }
    let member = |j: usize| j != i && vehicles[j].lane == lane;
    if let Some(lead) = leader_among(road, vehicles, lane, me.x, member) {
        if lead.gap < min_gap {
            return Err(LaneChangeRefused::GapAhead {
                gap: lead.gap,
                min: min_gap,
            });
        }
    }
    if let Some(n) = follower_among(vehicles, me.x, member) {
        let gap = me.x - me.length - vehicles[n].x;
        if gap < min_gap {
            return Err(LaneChangeRefused::GapBehind { gap, min: min_gap });
        }
    }
    Ok(())
}

/// The lane change vehicle `i` (not the robot) makes now, if any: a forced merge when
/// its lane ends, else, for the human, the discretionary model's choice (only if
/// `since_last` ≥ `min_interval`, s).
pub fn decide(
    config: &LaneChangeConfig,
    road: &Road,
    vehicles: &[Vehicle],
    i: usize,
    since_last: f64,
) -> Option<(i32, LaneChangeKind)> {
    let me = &vehicles[i];
    if road.end_of(me.lane).is_some() {
        return forced_merge(&config.forced, road, vehicles, i)
            .map(|lane| (lane, LaneChangeKind::Forced));
    }
    if me.class != VehicleClass::Human || since_last < config.min_interval {
        return None;
    }
    let lane = match config.model {
        LaneChangeModelKind::Mobil => mobil(&config.mobil, road, vehicles, i),
        LaneChangeModelKind::Scripted => scripted(&config.scripted, road, vehicles, i),
        LaneChangeModelKind::None => None,
    };
    lane.map(|lane| (lane, LaneChangeKind::Discretionary))
}

/// Adjacent lanes that exist and do not end, inner first.
fn discretionary_targets(road: &Road, lane: i32) -> impl Iterator<Item = i32> + '_ {
    [lane + 1, lane - 1]
        .into_iter()
        .filter(move |&l| road.has_lane(l) && road.end_of(l).is_none())
}

/// MOBIL's choice for vehicle `i` (module docs): the safe adjacent lane whose incentive
/// beats its threshold by the most, if any.
pub fn mobil(params: &MobilParams, road: &Road, vehicles: &[Vehicle], i: usize) -> Option<i32> {
    let c = &vehicles[i];
    let lane = c.lane;
    let in_lane = |j: usize, l: i32| j != i && vehicles[j].lane == l;
    let own = leader_among(road, vehicles, lane, c.x, |j| in_lane(j, lane));
    let a_c = c.idm.acceleration(c.v, own.map(|l| l.lead()));

    // Old follower o: ã_o − a_o when c leaves (o then follows c's old leader).
    let old_follower_gain = follower_among(vehicles, c.x, |j| in_lane(j, lane)).map_or(0.0, |o| {
        let fo = &vehicles[o];
        let with_c = leader_among(road, vehicles, lane, fo.x, |j| {
            j != o && (j == i || in_lane(j, lane))
        });
        let without_c = leader_among(road, vehicles, lane, fo.x, |j| j != o && in_lane(j, lane));
        fo.idm.acceleration(fo.v, without_c.map(|l| l.lead()))
            - fo.idm.acceleration(fo.v, with_c.map(|l| l.lead()))
    });

    let mut best: Option<(i32, f64)> = None;
    for target in discretionary_targets(road, lane) {
        if overlaps_in(vehicles, i, target) {
            continue;
        }
        let new_lead = leader_among(road, vehicles, target, c.x, |j| in_lane(j, target));
        if new_lead.is_some_and(|l| l.gap <= 0.0) {
            continue;
        }
        let a_c_new = c.idm.acceleration(c.v, new_lead.map(|l| l.lead()));
        if a_c_new < -params.safe_braking {
            continue;
        }
        // New follower n: ã_n − a_n when c cuts in ahead of it.
        let mut new_follower_gain = 0.0;
        if let Some(n) = follower_among(vehicles, c.x, |j| in_lane(j, target)) {
            let fnew = &vehicles[n];
            let gap = c.x - c.length - fnew.x;
            if gap <= 0.0 {
                continue;
            }
            let a_n_new = fnew.idm.acceleration(fnew.v, Some(Lead { gap, v: c.v }));
            if a_n_new < -params.safe_braking {
                continue;
            }
            let now = leader_among(road, vehicles, target, fnew.x, |j| {
                j != n && in_lane(j, target)
            });
            new_follower_gain = a_n_new - fnew.idm.acceleration(fnew.v, now.map(|l| l.lead()));
        }
        let incentive = a_c_new - a_c + params.politeness * (new_follower_gain + old_follower_gain);
        let threshold = if target > lane {
            params.threshold - params.inner_lane_bias
        } else {
            params.threshold + params.inner_lane_bias
        };
        let margin = incentive - threshold;
        if margin > 0.0 && best.is_none_or(|(_, m)| margin > m) {
            best = Some((target, margin));
        }
    }
    best.map(|(lane, _)| lane)
}

/// The authors' scripted rule for vehicle `i` (module docs): one lane inward.
pub fn scripted(
    params: &ScriptedParams,
    road: &Road,
    vehicles: &[Vehicle],
    i: usize,
) -> Option<i32> {
    let c = &vehicles[i];
    let target = c.lane + 1;
    if c.v >= params.max_speed || !discretionary_targets(road, c.lane).any(|l| l == target) {
        return None;
    }
    if overlaps_in(vehicles, i, target) {
        return None;
    }
    let member = |j: usize| j != i && vehicles[j].lane == target;
    let ahead = leader_among(road, vehicles, target, c.x, member).map_or(f64::INFINITY, |l| l.gap);
    let behind = follower_among(vehicles, c.x, member)
        .map_or(f64::INFINITY, |n| c.x - c.length - vehicles[n].x);
    (ahead > params.min_gap_ahead && behind > params.min_gap_behind).then_some(target)
}

/// Where vehicle `i`, in a lane that ends, merges now, if a target gap is safe
/// (module docs).
pub fn forced_merge(
    params: &ForcedMergeParams,
    road: &Road,
    vehicles: &[Vehicle],
    i: usize,
) -> Option<i32> {
    let c = &vehicles[i];
    discretionary_targets(road, c.lane).find(|&target| {
        if overlaps_in(vehicles, i, target) {
            return false;
        }
        let member = |j: usize| j != i && vehicles[j].lane == target;
        let ahead_ok = leader_among(road, vehicles, target, c.x, member)
            .is_none_or(|l| l.gap >= c.idm.min_gap + c.v * c.idm.time_gap);
        let behind_ok = follower_among(vehicles, c.x, member).is_none_or(|n| {
            let f = &vehicles[n];
            let gap = c.x - c.length - f.x;
            gap >= params.min_gap_behind
                && f.idm.acceleration(f.v, Some(Lead { gap, v: c.v })) >= -params.safe_braking
        });
        ahead_ok && behind_ok
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::idm::IdmParams;
    use crate::road::tests::straight;
    use crate::road::LaneEnd;
    use crate::vehicle::tests::car;

    fn human(lane: i32, x: f64, v: f64) -> Vehicle {
        car(0, VehicleClass::Human, lane, x, v)
    }

    fn slow(id: u32, lane: i32, x: f64, v: f64) -> Vehicle {
        Vehicle {
            idm: IdmParams {
                v0: v.max(0.1),
                ..IdmParams::default()
            },
            ..car(id, VehicleClass::Background, lane, x, v)
        }
    }

    #[test]
    fn mobil_changes_lane_when_blocked_by_a_slow_leader_and_the_target_lane_is_free() {
        // Human at 20 m/s, 30 m behind a car doing 12 m/s; the inner lane is empty.
        let vehicles = vec![human(0, 0.0, 20.0), slow(1, 0, 35.0, 12.0)];
        let choice = mobil(&MobilParams::default(), &straight(2), &vehicles, 0);
        assert_eq!(choice, Some(1));
        let config = LaneChangeConfig::default();
        assert_eq!(
            decide(&config, &straight(2), &vehicles, 0, f64::INFINITY),
            Some((1, LaneChangeKind::Discretionary))
        );
        // ...but not again before min_interval has passed.
        assert_eq!(decide(&config, &straight(2), &vehicles, 0, 1.0), None);
    }

    #[test]
    fn mobil_does_not_change_lane_when_the_target_gap_is_unsafe() {
        // Same slow leader, but a car doing 30 m/s is 8 m behind in the inner lane: it
        // would have to brake far harder than b_safe = 4 m/s².
        let vehicles = vec![
            human(0, 0.0, 20.0),
            slow(1, 0, 35.0, 12.0),
            car(2, VehicleClass::Background, 1, -13.0, 30.0),
        ];
        assert_eq!(
            mobil(&MobilParams::default(), &straight(2), &vehicles, 0),
            None
        );
        // Overlapping a vehicle of the target lane is never a candidate either.
        let beside = vec![
            human(0, 0.0, 20.0),
            slow(1, 0, 35.0, 12.0),
            car(2, VehicleClass::Background, 1, 2.0, 20.0),
        ];
        assert_eq!(
            mobil(&MobilParams::default(), &straight(2), &beside, 0),
            None
        );
    }

    #[test]
    fn mobil_keeps_lane_behind_a_leader_at_the_humans_own_pace() {
        // Following at the equilibrium gap, a = 0: an open inner lane offers at most
        // 0.43 m/s², below the default threshold.
        let p = IdmParams::default();
        let gap = p.equilibrium_gap(20.0).unwrap();
        let vehicles = vec![
            human(0, 0.0, 20.0),
            car(1, VehicleClass::Robot, 0, gap + 5.0, 20.0),
        ];
        assert_eq!(
            mobil(&MobilParams::default(), &straight(2), &vehicles, 0),
            None
        );
    }

    #[test]
    fn the_scripted_rule_moves_inward_below_19_m_s_with_10_m_ahead_and_40_m_behind() {
        let params = ScriptedParams::default();
        let road = straight(2);
        let base = vec![human(0, 0.0, 18.0)];
        assert_eq!(scripted(&params, &road, &base, 0), Some(1));
        let fast = vec![human(0, 0.0, 19.5)];
        assert_eq!(scripted(&params, &road, &fast, 0), None);
        let close_behind = vec![
            human(0, 0.0, 18.0),
            car(1, VehicleClass::Background, 1, -40.0, 20.0),
        ];
        // gap behind = 0 − 5 − (−40) = 35 m < 40 m
        assert_eq!(scripted(&params, &road, &close_behind, 0), None);
        let close_ahead = vec![
            human(0, 0.0, 18.0),
            car(1, VehicleClass::Background, 1, 14.0, 20.0),
        ];
        // gap ahead = 14 − 5 − 0 = 9 m < 10 m
        assert_eq!(scripted(&params, &road, &close_ahead, 0), None);
    }

    #[test]
    fn a_vehicle_in_an_ending_lane_merges_only_into_a_gap_it_would_follow_in() {
        let road = Road {
            lanes: 2,
            lane_end: Some(LaneEnd {
                lane: 0,
                x_end: 1000.0,
                sight_distance: 500.0,
            }),
        };
        let params = ForcedMergeParams::default();
        // Desired headway at 20 m/s: s0 + v·T = 32 m.
        let narrow = vec![
            human(0, 0.0, 20.0),
            car(1, VehicleClass::Background, 1, 30.0, 20.0),
            car(2, VehicleClass::Background, 1, -30.0, 20.0),
        ];
        assert_eq!(forced_merge(&params, &road, &narrow, 0), None);
        let wide = vec![
            human(0, 0.0, 20.0),
            car(1, VehicleClass::Background, 1, 37.0, 20.0),
            car(2, VehicleClass::Background, 1, -30.0, 20.0),
        ];
        assert_eq!(forced_merge(&params, &road, &wide, 0), Some(1));
        let config = LaneChangeConfig {
            model: LaneChangeModelKind::None,
            ..LaneChangeConfig::default()
        };
        assert_eq!(
            decide(&config, &road, &wide, 0, 0.0),
            Some((1, LaneChangeKind::Forced))
        );
    }
}
