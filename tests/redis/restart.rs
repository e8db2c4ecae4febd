//! A session outlives `kill -9` of the server that made it.

use crate::helpers::{
    belief_bits, bits, config, create, observation, serial, view, CoaxServer, RedisServer,
};
use serde_json::{json, Value};

#[tokio::test]
async fn a_session_survives_kill_9_of_the_server_to_the_last_bit() {
    let redis = RedisServer::start();
    let client = reqwest::Client::new();
    let mut first = CoaxServer::start(&redis.url()).await;
    let id = create(&client, &first.base, &config()).await;
    let sent: Vec<Value> = (1..=6).map(|k| observation(k, k % 4)).collect();
    let url = |base: &str| format!("{base}/v1/sessions/{id}/observations");
    let r = client
        .post(url(&first.base))
        .json(&json!({"observations": &sent[..3]}))
        .send()
        .await
        .expect("batch");
    assert_eq!(r.status(), reqwest::StatusCode::OK);
    for o in &sent[3..] {
        let r = client
            .post(url(&first.base))
            .json(o)
            .send()
            .await
            .expect("one");
        assert_eq!(r.status(), reqwest::StatusCode::OK);
    }
    let before = view(&client, &first.base, &id).await;
    first.kill_9();

    let second = CoaxServer::start(&redis.url()).await;
    let after = view(&client, &second.base, &id).await;
    assert_eq!(after, before);
    assert_eq!(belief_bits(&after), belief_bits(&before), "to the last bit");
    let reference = serial(&config(), &sent);
    assert_eq!(belief_bits(&after), bits(reference.belief().probs()));
    assert_eq!(after["steps"], 6);

    // The step rule survived too: the last request again is a replay.
    let replay: Value = client
        .post(url(&second.base))
        .json(&sent[5])
        .send()
        .await
        .expect("retry")
        .json()
        .await
        .expect("json");
    assert_eq!(replay["applied"], 0);
    let stale = client
        .post(url(&second.base))
        .json(&sent[1])
        .send()
        .await
        .expect("stale");
    assert_eq!(stale.status(), reqwest::StatusCode::CONFLICT);
}
