//! The served OpenAPI document must equal the committed `openapi/openapi.json`.
//! Regenerate with `UPDATE_OPENAPI=1 cargo test -j1 --test api openapi`
//! (or `cargo run -- openapi > openapi/openapi.json`).

use axum::http::StatusCode;
use serde_json::Value;

use crate::helpers::TestApp;

const COMMITTED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/openapi/openapi.json");

#[tokio::test]
async fn the_served_openapi_document_equals_the_committed_one() {
    let app = TestApp::new();
    let r = app.get("/openapi.json").await;
    assert_eq!(r.status, StatusCode::OK);
    let served = r.json();
    if std::env::var_os("UPDATE_OPENAPI").is_some() {
        // The same bytes as `coax openapi > openapi/openapi.json`.
        let text = coax::server::openapi().to_pretty_json().expect("json");
        std::fs::write(COMMITTED, text + "\n").expect("write openapi/openapi.json");
    }
    let committed: Value = serde_json::from_str(
        &std::fs::read_to_string(COMMITTED).expect("read openapi/openapi.json"),
    )
    .expect("committed document is JSON");
    assert!(
        served == committed,
        "openapi/openapi.json is stale: regenerate it with \
         `UPDATE_OPENAPI=1 cargo test --test api openapi`"
    );
}

/// Every operation of the route table, and nothing else: a route added to the table
/// without being listed here fails this test, so it cannot go unchecked.
const OPERATIONS: [(&str, &str); 10] = [
    ("/v1/sessions", "post"),
    ("/v1/sessions", "get"),
    ("/v1/sessions/{id}", "get"),
    ("/v1/sessions/{id}", "delete"),
    ("/v1/sessions/{id}/observations", "post"),
    ("/v1/sessions/{id}/plan", "post"),
    ("/v1/sessions/{id}/events", "get"),
    ("/healthz", "get"),
    ("/readyz", "get"),
    ("/metrics", "get"),
];

#[tokio::test]
async fn the_document_is_openapi_3_1_with_every_route_and_problem_bodies_for_errors() {
    let doc = TestApp::new().get("/openapi.json").await.json();
    assert!(doc["openapi"]
        .as_str()
        .is_some_and(|v| v.starts_with("3.1")));
    const METHODS: [&str; 8] = [
        "get", "put", "post", "delete", "options", "head", "patch", "trace",
    ];
    let mut documented: Vec<(String, String)> = Vec::new();
    for (path, item) in doc["paths"].as_object().expect("paths") {
        for method in item.as_object().expect("path item").keys() {
            if METHODS.contains(&method.as_str()) {
                documented.push((path.clone(), method.clone()));
            }
        }
    }
    let mut expected: Vec<(String, String)> = OPERATIONS
        .iter()
        .map(|(p, m)| (p.to_string(), m.to_string()))
        .collect();
    documented.sort();
    expected.sort();
    assert_eq!(
        documented, expected,
        "the documented operations are not the list"
    );
    for (path, method) in OPERATIONS {
        let op = &doc["paths"][path][method];
        let responses = op["responses"].as_object().expect("responses");
        for (status, response) in responses {
            if status.starts_with('4') || status.starts_with('5') {
                assert!(
                    response["content"]["application/problem+json"].is_object(),
                    "{method} {path} {status} has no problem body"
                );
            }
        }
    }
}

/// Every `default` the document states is the value the server fills in: for a type
/// with a `Default` impl, that value's field (serialised with serde_json); for
/// `SessionConfig`, `PlanRequest` and `VehicleState`, whose required fields have no
/// default, the field of a minimal body deserialised and serialised again. A schema
/// that gains a `default` must be listed here, and a `Default` type must document
/// every one of its fields' defaults.
#[test]
fn every_default_in_the_document_is_the_one_the_server_fills_in() {
    use coax::wire;

    fn filled<T: serde::de::DeserializeOwned + serde::Serialize>(body: Value) -> Value {
        let value: T = serde_json::from_value(body).expect("minimal body");
        serde_json::to_value(value).expect("serialise")
    }
    fn default_of<T: Default + serde::Serialize>() -> Value {
        serde_json::to_value(T::default()).expect("serialise")
    }

    // (schema, the filled-in value, whether it is a `Default` type)
    let filled_in: Vec<(&str, Value, bool)> = vec![
        ("HumanConfig", default_of::<wire::HumanConfig>(), true),
        ("FeatureWeights", default_of::<wire::FeatureWeights>(), true),
        ("RobotConfig", default_of::<wire::RobotConfig>(), true),
        ("SpeedBand", default_of::<wire::SpeedBand>(), true),
        (
            "BackgroundConfig",
            default_of::<wire::BackgroundConfig>(),
            true,
        ),
        ("BeliefConfig", default_of::<wire::BeliefConfig>(), true),
        (
            "SessionConfig",
            filled::<wire::SessionConfig>(serde_json::json!({
                "parameters": [{"name": "desired_velocity", "min": 20, "max": 30, "count": 3}]
            })),
            false,
        ),
        (
            "PlanRequest",
            filled::<wire::PlanRequest>(serde_json::json!({
                "mode": "probe",
                "state": {"vehicles": []}
            })),
            false,
        ),
        (
            "VehicleState",
            filled::<wire::VehicleState>(serde_json::json!({
                "id": "h", "role": "human", "lane": 0, "x": 0.0, "v": 0.0
            })),
            false,
        ),
    ];

    let doc = serde_json::to_value(coax::server::openapi()).expect("document is JSON");
    let schemas = doc["components"]["schemas"].as_object().expect("schemas");
    let mut checked = 0;
    for (name, schema) in schemas {
        let Some(properties) = schema["properties"].as_object() else {
            continue;
        };
        let with_default: Vec<_> = properties
            .iter()
            .filter(|(_, p)| p.get("default").is_some())
            .collect();
        let entry = filled_in.iter().find(|(n, _, _)| n == name);
        let Some((_, value, is_default_type)) = entry else {
            assert!(
                with_default.is_empty(),
                "schema {name} states defaults but this test does not know its Rust default"
            );
            continue;
        };
        if *is_default_type {
            for field in properties.keys() {
                // Object defaults are left out for SDK generators (routes::openapi).
                assert_eq!(
                    properties[field].get("default").is_some(),
                    !value[field].is_object(),
                    "{name}.{field}: a default the document should state (or, an object, \
                     leave out)"
                );
            }
        }
        let all_objects = properties.keys().all(|f| value[f].is_object());
        assert!(
            !with_default.is_empty() || all_objects,
            "{name} states no default"
        );
        for (field, property) in with_default {
            assert_eq!(
                property["default"], value[field],
                "{name}.{field}: the document's default is not the server's"
            );
            checked += 1;
        }
    }
    for (name, _, _) in &filled_in {
        assert!(
            schemas.contains_key(*name),
            "no schema {name} in the document"
        );
    }
    assert!(checked >= 30, "only {checked} defaults checked");
}

/// What "Try it out" in `/docs` sends: each request body's example in the document,
/// sent as is (to a session created from the `SessionConfig` example where the path
/// names one), is answered 2xx; so are the two forms of an observation request.
#[tokio::test]
async fn every_request_example_in_the_document_sent_as_is_is_answered_2xx() {
    let text = std::fs::read_to_string(COMMITTED).expect("the committed document");
    let doc: Value = serde_json::from_str(&text).expect("JSON");
    let example = |name: &str| doc["components"]["schemas"][name]["example"].clone();
    let app = TestApp::new();
    let mut sent = Vec::new();
    for (path, ops) in doc["paths"].as_object().expect("paths") {
        for (method, op) in ops.as_object().expect("operations") {
            let schema = &op["requestBody"]["content"]["application/json"]["schema"]["$ref"];
            let Some(name) = schema.as_str().and_then(|r| r.rsplit('/').next()) else {
                continue;
            };
            let mut bodies = vec![(name.to_string(), example(name))];
            if name == "ObservationRequest" {
                for form in ["Observation", "ObservationBatch"] {
                    bodies.push((form.to_string(), example(form)));
                }
            }
            for (name, body) in bodies {
                assert!(body.is_object(), "{method} {path}: {name} has no example");
                let uri = if path.contains("{id}") {
                    let id = app.create_session(&example("SessionConfig")).await;
                    path.replace("{id}", &id)
                } else {
                    path.clone()
                };
                let r = app.post(&uri, &body).await;
                assert!(
                    r.status.is_success(),
                    "{method} {path} with the {name} example: {} {}",
                    r.status,
                    r.text()
                );
                sent.push(name);
            }
        }
    }
    sent.sort();
    assert_eq!(
        sent,
        [
            "Observation",
            "ObservationBatch",
            "ObservationRequest",
            "PlanRequest",
            "SessionConfig"
        ]
    );
}

/// Every JSON answer of a 2xx in the document has an example, and each example reads
/// back as the type the server answers with.
#[test]
fn every_answer_in_the_document_has_an_example_of_its_own_type() {
    let text = std::fs::read_to_string(COMMITTED).expect("the committed document");
    let doc: Value = serde_json::from_str(&text).expect("JSON");
    let mut named = std::collections::BTreeSet::new();
    for (path, ops) in doc["paths"].as_object().expect("paths") {
        for (method, op) in ops.as_object().expect("operations") {
            for (status, answer) in op["responses"].as_object().expect("responses") {
                let schema = &answer["content"]["application/json"]["schema"]["$ref"];
                let (true, Some(name)) = (
                    status.starts_with('2'),
                    schema.as_str().and_then(|r| r.rsplit('/').next()),
                ) else {
                    continue;
                };
                let example = &doc["components"]["schemas"][name]["example"];
                assert!(
                    example.is_object(),
                    "{method} {path} {status}: {name} has no example"
                );
                named.insert(name.to_string());
            }
        }
    }
    let example = |name: &str| doc["components"]["schemas"][name]["example"].clone();
    for name in &named {
        let e = example(name);
        let read = match name.as_str() {
            "SessionView" => serde_json::from_value::<coax::wire::SessionView>(e).map(|_| ()),
            "SessionList" => serde_json::from_value::<coax::wire::SessionList>(e).map(|_| ()),
            "ObservationResponse" => {
                serde_json::from_value::<coax::wire::ObservationResponse>(e).map(|_| ())
            }
            "PlanResponse" => serde_json::from_value::<coax::wire::PlanResponse>(e).map(|_| ()),
            "Health" => match e["status"].as_str() {
                Some("ok") => Ok(()),
                _ => panic!("Health example {e}"),
            },
            other => panic!("{other}: an answer this test does not know; add it"),
        };
        read.unwrap_or_else(|err| panic!("the {name} example does not read back: {err}"));
    }
    let problem = example("Problem");
    serde_json::from_value::<coax::wire::Problem>(problem).expect("the Problem example");
}
