//! The Redis session store against a real `redis-server` (started by each test on a
//! free loopback port, in a temporary directory, and stopped at the end), and the
//! real `coax` binary over it: restarts, replicas, Redis outages.
//!
//! A separate test binary from `tests/api` because every test here manages
//! processes. Redis over TLS (`rediss://`, certificates made by [`certs`]) and with
//! a password or an ACL user are in [`tls`] and [`auth`]. `redis-server` must be on `PATH` (or named by `COAX_REDIS_SERVER`):
//! without it these tests fail, they do not skip.

mod auth;
mod certs;
mod events;
mod events_numbering;
mod events_outage;
mod helpers;
mod outage;
mod replicas;
mod restart;
mod store;
mod tls;
