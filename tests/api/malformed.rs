//! A corpus of malformed request bodies, each with the answer it must get, sent to
//! `POST /v1/sessions` and to `POST /v1/sessions/{id}/observations`. None may
//! change anything, and every answer is a problem document.
//!
//! Duplicate keys: serde's derived structs refuse a field given twice ("duplicate
//! field"), so `{"step": 1, "step": 2}` is 422 naming it rather than silently
//! keeping the last value, as `serde_json::Value` would.

use axum::http::{Method, StatusCode};
use coax::server::SessionStore;

use crate::helpers::{config, observation, TestApp};

/// What a malformed body must be answered with.
struct Case {
    name: &'static str,
    body: Vec<u8>,
    content_type: &'static str,
    status: StatusCode,
    /// The problem type's slug (`about:blank` for bare statuses).
    kind: &'static str,
}

fn case(
    name: &'static str,
    body: impl Into<Vec<u8>>,
    status: StatusCode,
    kind: &'static str,
) -> Case {
    Case {
        name,
        body: body.into(),
        content_type: "application/json",
        status,
        kind,
    }
}

const MALFORMED: &str = "urn:coax:problem:malformed-json";
const INVALID: &str = "urn:coax:problem:invalid-request";
const BLANK: &str = "about:blank";

fn nested_arrays(depth: usize) -> Vec<u8> {
    format!("{}{}", "[".repeat(depth), "]".repeat(depth)).into_bytes()
}

/// Bodies that are wrong whatever the endpoint.
fn common_cases() -> Vec<Case> {
    let ten_mb = format!(r#"{{"pad": "{}"}}"#, "x".repeat(10 * 1024 * 1024));
    let mut deep_inside = br#"{"parameters": "#.to_vec();
    deep_inside.extend(nested_arrays(10_000));
    deep_inside.push(b'}');
    vec![
        case("empty body", "", StatusCode::BAD_REQUEST, MALFORMED),
        case(
            "whitespace only",
            "  \n ",
            StatusCode::BAD_REQUEST,
            MALFORMED,
        ),
        case(
            "truncated object",
            r#"{"parameters": [{"name": "#,
            StatusCode::BAD_REQUEST,
            MALFORMED,
        ),
        case(
            "truncated string",
            r#"{"parameters": "abc"#,
            StatusCode::BAD_REQUEST,
            MALFORMED,
        ),
        case("trailing text", "{} {}", StatusCode::BAD_REQUEST, MALFORMED),
        case(
            "10 000 nested arrays",
            nested_arrays(10_000),
            StatusCode::BAD_REQUEST,
            MALFORMED,
        ),
        case(
            "10 000 nested arrays in a field",
            deep_inside,
            StatusCode::BAD_REQUEST,
            MALFORMED,
        ),
        case(
            "10 000 nested objects",
            format!("{}1{}", r#"{"a":"#.repeat(10_000), "}".repeat(10_000)),
            StatusCode::BAD_REQUEST,
            MALFORMED,
        ),
        case(
            "a NaN literal",
            r#"{"dt": NaN}"#,
            StatusCode::BAD_REQUEST,
            MALFORMED,
        ),
        case(
            "an Infinity literal",
            r#"{"dt": Infinity}"#,
            StatusCode::BAD_REQUEST,
            MALFORMED,
        ),
        case(
            "a -Infinity literal",
            r#"{"dt": -Infinity}"#,
            StatusCode::BAD_REQUEST,
            MALFORMED,
        ),
        case(
            "a leading zero",
            r#"{"dt": 01}"#,
            StatusCode::BAD_REQUEST,
            MALFORMED,
        ),
        case(
            "single quotes",
            "{'dt': 0.1}",
            StatusCode::BAD_REQUEST,
            MALFORMED,
        ),
        case(
            "a comment",
            "{/* hi */}",
            StatusCode::BAD_REQUEST,
            MALFORMED,
        ),
        case(
            "not UTF-8",
            b"{\"dt\": \"\xff\xfe\"}".to_vec(),
            StatusCode::BAD_REQUEST,
            MALFORMED,
        ),
        case(
            "a lone surrogate escape",
            r#"{"x": "\ud800"}"#,
            StatusCode::BAD_REQUEST,
            MALFORMED,
        ),
        case(
            "a number out of range",
            r#"{"dt": 1e999}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "a negative number out of range",
            r#"{"dt": -1e999}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case("null", "null", StatusCode::UNPROCESSABLE_ENTITY, INVALID),
        case(
            "a top-level array",
            "[]",
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "a top-level number",
            "17",
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "a top-level string",
            r#""hello""#,
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case("a 10 MB body", ten_mb, StatusCode::PAYLOAD_TOO_LARGE, BLANK),
        Case {
            content_type: "text/plain",
            ..case(
                "a text content type",
                "{}",
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                BLANK,
            )
        },
    ]
}

fn config_cases() -> Vec<Case> {
    let valid = config().to_string();
    let parameters = &valid[1..valid.len() - 1];
    vec![
        case(
            "an unknown field",
            r#"{"parameters": [], "colour": "red"}"#
                .replace("[]", &config()["parameters"].to_string()),
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "a duplicate key",
            format!("{{{parameters}, {parameters}}}"),
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "a string where a number goes",
            r#"{"parameters": [{"name": "desired_velocity", "min": "ten", "max": 30, "count": 5}]}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "a huge integer count",
            r#"{"parameters": [{"name": "desired_velocity", "min": 10, "max": 30, "count": 123456789012345678901234567890}]}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "a count past u64",
            r#"{"parameters": [{"name": "desired_velocity", "min": 10, "max": 30, "count": 18446744073709551616}]}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "a count past the hypothesis limit",
            r#"{"parameters": [{"name": "desired_velocity", "min": 10, "max": 30, "count": 4294967297}]}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "a negative count",
            r#"{"parameters": [{"name": "desired_velocity", "min": 10, "max": 30, "count": -5}]}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "a fractional count",
            r#"{"parameters": [{"name": "desired_velocity", "min": 10, "max": 30, "count": 5.5}]}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "a huge dt",
            r#"{"dt": 1e308, "parameters": [{"name": "desired_velocity", "min": 10, "max": 30, "count": 5}]}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "parameters missing",
            "{}",
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
    ]
}

fn observation_cases() -> Vec<Case> {
    let valid = observation(1, 0).to_string();
    let inner = &valid[1..valid.len() - 1];
    vec![
        case(
            "a duplicate step",
            format!(r#"{{{inner}, "step": 2}}"#),
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "an unknown field",
            format!(r#"{{{inner}, "colour": "red"}}"#),
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "a string step",
            valid.replace(r#""step":1"#, r#""step":"1""#),
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "a step past u64",
            valid.replace(r#""step":1"#, r#""step":18446744073709551616"#),
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "a huge action",
            valid.replace(r#""human_action":0.25"#, r#""human_action":1e308"#),
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "a position of 1e400",
            valid.replace(r#""x":30.0"#, r#""x":1e400"#),
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "a duplicate batch key",
            r#"{"observations": [], "observations": []}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
        case(
            "a batch of strings",
            r#"{"observations": ["a", "b"]}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            INVALID,
        ),
    ]
}

async fn check(app: &TestApp, uri: &str, cases: Vec<Case>) -> Vec<String> {
    let mut wrong = Vec::new();
    for c in cases {
        let r = app
            .request(Method::POST, uri, Some(c.content_type), c.body)
            .await;
        let is_problem = r.content_type.as_deref() == Some("application/problem+json");
        let kind = if is_problem {
            r.json()["type"].clone()
        } else {
            serde_json::Value::Null
        };
        if r.status != c.status || !is_problem || kind != c.kind {
            let text = r.text();
            wrong.push(format!(
                "{uri} {}: expected {} {}, got {} {kind} {}",
                c.name,
                c.status,
                c.kind,
                r.status,
                &text[..text.len().min(300)]
            ));
        }
    }
    wrong
}

#[tokio::test]
async fn every_malformed_body_gets_its_answer_and_changes_nothing() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    let r = app.observe(&id, &observation(1, 0)).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let before = app.session(&id).await;

    let mut wrong = check(&app, "/v1/sessions", common_cases()).await;
    wrong.extend(check(&app, "/v1/sessions", config_cases()).await);
    let observations = format!("/v1/sessions/{id}/observations");
    wrong.extend(check(&app, &observations, common_cases()).await);
    let mut obs = observation_cases();
    // Step 1 is applied: the same step with another body would be a 409, so the
    // observation cases use step 2.
    for c in &mut obs {
        let text = String::from_utf8_lossy(&c.body)
            .replace(r#""step":1,"#, r#""step":2,"#)
            .replace(r#""step":1}"#, r#""step":2}"#);
        c.body = text.into_bytes();
    }
    wrong.extend(check(&app, &observations, obs).await);
    assert!(
        wrong.is_empty(),
        "{} wrong answers:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
    assert_eq!(app.store.live_sessions(), 1);
    assert_eq!(app.session(&id).await, before);
}
