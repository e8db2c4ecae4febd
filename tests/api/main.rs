//! Integration tests of the HTTP API (`docs/model.md` §6), all in one test binary.

mod bad_input;
mod cancel;
mod connections;
mod cors;
mod end_to_end;
mod events;
mod failures;
mod fairness;
mod hardening;
mod helpers;
mod limits;
mod listing;
mod logs;
mod malformed;
mod models;
mod observations;
mod openapi;
mod operations;
mod plan;
mod process_metrics;
mod request_id;
mod sessions;
mod shutdown;
mod store;
mod tenants;
mod ui;
