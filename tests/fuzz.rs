//! Fuzzing on stable Rust with proptest (`cargo fuzz` needs nightly): arbitrary
//! bytes and arbitrary JSON values into the decoding and validation path of every
//! request body never panic, and arbitrary finite observations within the limits
//! never make a belief NaN, negative or unnormalised.

use coax::model::Session;
use coax::server::decode_json as decode;
use coax::wire::{self, validate_batch};
use coax::Limits;
use proptest::prelude::*;
use serde_json::{json, Value};

/// Decodes `bytes` as every request body type and validates what decodes.
fn decode_and_validate(bytes: &[u8]) {
    let limits = Limits::default();
    if let Ok(config) = decode::<wire::SessionConfig>(bytes) {
        if let Ok(model) = config.validate(&limits) {
            // A valid configuration builds a session with a proper belief.
            assert_belief_is_sound(Session::new(model).belief().probs());
        }
    }
    if let Ok(o) = decode::<wire::Observation>(bytes) {
        let _ = o.validate("", &limits);
    }
    if let Ok(batch) = decode::<wire::ObservationBatch>(bytes) {
        let _ = validate_batch(&batch.observations, &limits);
    }
    if let Ok(plan) = decode::<wire::PlanRequest>(bytes) {
        let _ = plan.validate(&limits);
    }
}

fn assert_belief_is_sound(probs: &[f64]) {
    assert!(!probs.is_empty());
    assert!(
        probs.iter().all(|p| p.is_finite() && *p >= 0.0),
        "belief has a NaN, infinite or negative entry: {probs:?}"
    );
    let sum: f64 = probs.iter().sum();
    assert!((sum - 1.0).abs() < 1e-9, "belief sums to {sum}");
}

/// Any JSON value, a few levels deep, biased towards the keys the bodies use.
fn json_value() -> impl Strategy<Value = Value> {
    let key = prop_oneof![
        Just("parameters".to_string()),
        Just("name".to_string()),
        Just("min".to_string()),
        Just("max".to_string()),
        Just("count".to_string()),
        Just("step".to_string()),
        Just("state".to_string()),
        Just("vehicles".to_string()),
        Just("observations".to_string()),
        Just("mode".to_string()),
        Just("horizon".to_string()),
        "[a-z_]{0,8}",
    ];
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        any::<i64>().prop_map(Value::from),
        any::<u64>().prop_map(Value::from),
        any::<f64>()
            .prop_filter("finite", |f| f.is_finite())
            .prop_map(Value::from),
        prop_oneof![
            Just("desired_velocity".to_string()),
            Just("probe".to_string()),
            Just("robot".to_string()),
            Just("human".to_string()),
            ".{0,12}",
        ]
        .prop_map(Value::from),
    ];
    leaf.prop_recursive(4, 64, 8, move |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(Value::from),
            prop::collection::vec((key.clone(), inner), 0..6)
                .prop_map(|pairs| Value::Object(pairs.into_iter().collect())),
        ]
    })
}

/// A valid configuration with a random grid over one or two parameters.
fn session_config() -> impl Strategy<Value = Value> {
    (
        prop_oneof![Just("features"), Just("idm")],
        prop_oneof![
            Just("desired_velocity"),
            Just("desired_headway"),
            Just("time_gap"),
            Just("min_gap"),
            Just("a_max"),
            Just("b")
        ],
        0.1f64..5.0,
        1u64..12,
        prop::option::of(1u64..6),
        0.0f64..0.5,
        0.1f64..10.0,
    )
        .prop_map(|(model, name, width, count, second, mixing, rationality)| {
            // The features model estimates the desired speed and headway, IDM the
            // desired speed and its own parameters.
            let model = match name {
                "desired_velocity" => model,
                "desired_headway" => "features",
                _ => "idm",
            };
            let (lo, hi) = match name {
                "desired_headway" => (10.0, 10.0 + 10.0 * width),
                "desired_velocity" => (5.0, 5.0 + 10.0 * width),
                "time_gap" => (0.5, 0.5 + width),
                "min_gap" => (1.0, 1.0 + width),
                "a_max" => (0.3, 0.3 + width),
                _ => (0.5, 0.5 + width),
            };
            let mut parameters = vec![json!({"name": name, "min": lo, "max": hi, "count": count})];
            if let (Some(n), false) = (second, name == "desired_velocity") {
                parameters
                    .push(json!({"name": "desired_velocity", "min": 10, "max": 30, "count": n}));
            }
            json!({
                "parameters": parameters,
                "human": {"model": model, "rationality": rationality},
                "belief": {"mixing": mixing}
            })
        })
}

/// An observation at `step` whose numbers are finite and within the limits.
fn observation(step: u64) -> impl Strategy<Value = Value> {
    (
        -1000.0f64..1000.0,
        0.0f64..60.0,
        -1000.0f64..1000.0,
        0.0f64..60.0,
        -1000.0f64..1000.0,
        0.0f64..60.0,
        prop::bool::ANY,
        -100.0f64..100.0,
        -100.0f64..100.0,
    )
        .prop_map(move |(xr, vr, xh, vh, xb, vb, same_lane, ur, uh)| {
            json!({
                "step": step,
                "state": {"vehicles": [
                    {"id": "robot", "role": "robot", "lane": 0, "x": xr, "v": vr},
                    {"id": "human", "role": "human", "lane": if same_lane { 0 } else { 1 }, "x": xh, "v": vh},
                    {"id": "car", "role": "background", "lane": 0, "x": xb, "v": vb}
                ]},
                "robot_action": ur,
                "human_action": uh
            })
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic_the_decoder_or_the_validators(
        bytes in prop::collection::vec(any::<u8>(), 0..512)
    ) {
        decode_and_validate(&bytes);
    }

    #[test]
    fn arbitrary_json_text_never_panics_the_decoder_or_the_validators(text in "[\\[\\]{}:,\"0-9eE.+\\-a-z \\\\]{0,256}") {
        decode_and_validate(text.as_bytes());
    }

    #[test]
    fn arbitrary_json_values_never_panic_the_decoder_or_the_validators(value in json_value()) {
        decode_and_validate(value.to_string().as_bytes());
        // The same value as each body's field, to get past the first key.
        for wrapper in ["parameters", "state", "observations", "human"] {
            decode_and_validate(json!({ wrapper: value.clone() }).to_string().as_bytes());
        }
    }

    #[test]
    fn finite_observations_within_the_limits_never_make_the_belief_nan(
        config in session_config(),
        observations in (1u64..6).prop_flat_map(|n| {
            (1..=n).map(observation).collect::<Vec<_>>()
        }),
    ) {
        let limits = Limits::default();
        let config: wire::SessionConfig = serde_json::from_value(config).expect("config decodes");
        let model = config.validate(&limits).expect("config is valid");
        let mut session = Session::new(model);
        for o in observations {
            let o: wire::Observation = serde_json::from_value(o).expect("observation decodes");
            let o = o.validate("", &limits).expect("observation is valid");
            // Refusing an observation no hypothesis explains is allowed; the belief
            // must stay sound either way.
            let _ = session.observe(&[o]);
            assert_belief_is_sound(session.belief().probs());
            prop_assert!(session.belief().entropy().is_finite());
        }
    }
}
