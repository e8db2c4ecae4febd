//! A Redis that asks for a password (`requirepass`), or for an ACL user with
//! rights to Coax's keys only, as managed Redis services set up.

use reqwest::StatusCode;

use crate::helpers::{config, create, observation, view, CoaxServer, RedisOptions, RedisServer};

fn redis_with(args: &[&str]) -> RedisServer {
    RedisServer::start_with(RedisOptions {
        args: args.iter().map(|a| a.to_string()).collect(),
        ..RedisOptions::default()
    })
}

async fn status(client: &reqwest::Client, url: String) -> StatusCode {
    client.get(url).send().await.expect("request").status()
}

/// Creates a session on `base`, applies one observation and reads it back.
async fn round_trip(client: &reqwest::Client, base: &str) {
    let id = create(client, base, &config()).await;
    let r = client
        .post(format!("{base}/v1/sessions/{id}/observations"))
        .json(&observation(1, 3))
        .send()
        .await
        .expect("observe");
    assert_eq!(r.status(), StatusCode::OK);
    assert_eq!(view(client, base, &id).await["steps"], 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_password_in_the_url_is_sent_and_a_wrong_one_is_unavailable() {
    let redis = redis_with(&["--requirepass", "p@ss%w0rd"]);
    let client = reqwest::Client::new();
    // Percent-encoded as URLs need: `@` is %40, `%` is %25.
    let good = CoaxServer::start(&redis.url_with_auth(":p%40ss%25w0rd@")).await;
    assert_eq!(
        status(&client, format!("{}/readyz", good.base)).await,
        StatusCode::OK
    );
    round_trip(&client, &good.base).await;

    for auth in ["", ":wrong@"] {
        let bad = CoaxServer::start(&redis.url_with_auth(auth)).await;
        assert_eq!(
            status(&client, format!("{}/readyz", bad.base)).await,
            StatusCode::SERVICE_UNAVAILABLE,
            "auth {auth:?}"
        );
        let r = client
            .post(format!("{}/v1/sessions", bad.base))
            .json(&config())
            .send()
            .await
            .expect("create");
        assert_eq!(r.status(), StatusCode::SERVICE_UNAVAILABLE, "auth {auth:?}");
        assert!(r.headers().contains_key("retry-after"));
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_acl_user_limited_to_the_coax_keys_is_enough() {
    // No default user; `coax` may touch `coax:*` keys only and run no
    // administrative command (`CONFIG` is @dangerous): Coax then warns that it
    // cannot check the eviction policy and serves.
    let redis = redis_with(&[
        "--user",
        "default",
        "off",
        "--user",
        "coax",
        "on",
        ">c0ax-pw",
        "~coax:*",
        "+@all",
        "-@dangerous",
    ]);
    let client = reqwest::Client::new();
    let coax = CoaxServer::start(&redis.url_with_auth("coax:c0ax-pw@")).await;
    assert_eq!(
        status(&client, format!("{}/readyz", coax.base)).await,
        StatusCode::OK
    );
    round_trip(&client, &coax.base).await;

    let stranger = CoaxServer::start(&redis.url_with_auth("coax:not-it@")).await;
    assert_eq!(
        status(&client, format!("{}/readyz", stranger.base)).await,
        StatusCode::SERVICE_UNAVAILABLE
    );
}
