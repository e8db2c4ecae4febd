//! Integration tests of the HTTP API (`docs/model.md` §6), all in one test binary.

mod bad_input;
mod cancel;
mod connections;
mod end_to_end;
mod events;
mod failures;
mod hardening;
mod helpers;
mod limits;
mod malformed;
mod models;
mod observations;
mod openapi;
mod operations;
mod plan;
mod sessions;
mod shutdown;
mod store;
mod tenants;
