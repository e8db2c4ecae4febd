//! Belief updates in a loop, to count their instructions with valgrind: the
//! `likelihoods+update` case of `benches/belief.rs` (same session, state and
//! observation), `n` times. A machine-independent measure of the update's work, which
//! the host's load does not change; `benches/belief_instructions.sh` runs it twice
//! under callgrind and divides the difference by the number of updates.
//!
//! With a fourth argument `observe`, each iteration is the whole `Session::observe`
//! of that observation on a fresh copy of the session (the bench's `observe` case:
//! step rule, fingerprint, the predictive residual, likelihoods, update, evidence,
//! `jsd_step`), the model's work behind one `POST …/observations`.
//!
//! The model `two_families` is `benches/common`'s `two_families_config`: both
//! families × 30 desired velocities (|Φ| 60), or the same × 5 β (|Φ| 300), the
//! bench's `two_families_x30` and `two_families_x30_x5_beta`.
//!
//! ```text
//! cargo run --release --example belief_instructions -- features 900 1000
//! cargo run --release --example belief_instructions -- idm 900 1000 observe
//! cargo run --release --example belief_instructions -- two_families 300 1000
//! ```

#[path = "../benches/common/mod.rs"]
mod common;

use std::sync::Arc;

use coax::model::Session;
use coax::wire::HumanModelName;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage =
        "usage: belief_instructions features|idm 30|900 UPDATES [observe], or two_families 60|300 …";
    let (model, phi, n, observe) = match &args[..] {
        [model, phi, n] => (model, phi, n, false),
        [model, phi, n, mode] if mode == "observe" => (model, phi, n, true),
        _ => panic!("{usage}"),
    };
    let cfg = match (model.as_str(), phi.as_str()) {
        ("two_families", "60") => common::two_families_config(false),
        ("two_families", "300") => common::two_families_config(true),
        (model, phi) => {
            let model = match model {
                "features" => HumanModelName::Features,
                "idm" => HumanModelName::Idm,
                _ => panic!("{usage}"),
            };
            let joint = match phi {
                "30" => false,
                "900" => true,
                _ => panic!("{usage}"),
            };
            common::belief_config(&[model], joint)
        }
    };
    let n: usize = n.parse().expect(usage);
    let hypotheses = cfg.hypotheses();
    let o = common::belief_observation(1);
    let mut log_lik = Vec::with_capacity(hypotheses.len());
    let mut check = 0.0;
    if observe {
        let session = Session::new(Arc::clone(&cfg));
        for _ in 0..n {
            let mut s = session.clone();
            s.observe(std::slice::from_ref(&o))
                .expect("an observation the hypotheses allow");
            check += s.belief().probs()[0];
        }
        println!(
            "{n} observations of {} hypotheses, Σ b[0] = {check:e}",
            hypotheses.len()
        );
        return;
    }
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
