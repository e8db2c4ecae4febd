//! `coax-sim`: the ground-truth traffic world that Coax's robot drives in.
//!
//! The world simulates every vehicle (`docs/model.md` §2 dynamics, Treiber's IDM for
//! the human and the background traffic, MOBIL or the authors' rule for the human's
//! lane changes), takes the robot's acceleration and lane changes from a
//! [`controller::RobotController`], and records what happened for the paper's figures.
//! The server never sees the world's own parameters.
//!
//! Driving it step by step:
//!
//! ```
//! use coax_sim::controller::{HoldSpeed, RobotController};
//! use coax_sim::scenario::ScenarioConfig;
//!
//! let config = ScenarioConfig::scenario1();
//! let mut world = config.build().unwrap();
//! let mut robot = HoldSpeed::new(20.0);
//! for _ in 0..100 {
//!     let before = world.vehicles().to_vec(); // the state s of the observation
//!     let command = robot.act(world.t(), &world);
//!     world.step(&command).unwrap();
//!     let (u_r, u_h) = (world.robot().unwrap().a, world.human().unwrap().a);
//!     # let _ = (before, u_r, u_h);
//! }
//! let gap = world.leader_of(coax_sim::scenario::HUMAN_ID).unwrap().gap;
//! assert!(gap > 0.0);
//! ```

pub mod coax_robot;
pub mod collision;
pub mod command;
pub mod controller;
pub mod delayed_driver;
pub mod idm;
pub mod lane_change;
pub mod metrics;
pub mod output;
pub mod overrides;
pub mod paper;
pub mod paper_run;
pub mod plot;
pub mod png;
pub mod road;
pub mod run;
pub mod scenario;
pub mod study;
pub mod vehicle;
pub mod world;
