//! Belief updates in a loop, to count their instructions with valgrind: the
//! `likelihoods+update` case of `benches/belief.rs` (same session, state and
//! observation), `n` times. A machine-independent measure of the update's work, which
//! the host's load does not change; `benches/belief_instructions.sh` runs it twice
//! under callgrind and divides the difference by the number of updates.
//!
//! ```text
//! cargo run --release --example belief_instructions -- features 900 1000
//! ```

#[path = "../benches/common/mod.rs"]
mod common;

use coax::wire::HumanModelName;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: belief_instructions features|idm 30|900 UPDATES";
    let [model, phi, n] = &args[..] else {
        panic!("{usage}");
    };
    let model = match model.as_str() {
        "features" => HumanModelName::Features,
        "idm" => HumanModelName::Idm,
        _ => panic!("{usage}"),
    };
    let joint = match phi.as_str() {
        "30" => false,
        "900" => true,
        _ => panic!("{usage}"),
    };
    let n: usize = n.parse().expect(usage);
    let cfg = common::belief_config(&[model], joint);
    let hypotheses = cfg.hypotheses();
    let o = common::belief_observation(1);
    let mut log_lik = Vec::with_capacity(hypotheses.len());
    let mut check = 0.0;
    for _ in 0..n {
        let mut belief = cfg.prior.clone();
        common::likelihoods_and_update(&cfg, &hypotheses, &o, &mut log_lik, &mut belief);
        check += belief.probs()[0];
    }
    println!(
        "{n} updates of {} hypotheses, Σ b[0] = {check:e}",
        hypotheses.len()
    );
}
