//! `coax`: serve the API, print its OpenAPI document (`coax openapi`), or probe a
//! running server (`coax healthcheck`).

use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use coax::server::{Application, Command, Settings};

// Measured against glibc's malloc in loadtests/README.md: less server CPU per
// request, more resident memory per idle connection (both figures there).
#[cfg(feature = "mimalloc")]
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[tokio::main]
async fn main() -> ExitCode {
    let settings = Settings::parse();
    if let Some(Command::Openapi) = settings.command {
        let doc = coax::server::openapi();
        match doc.to_pretty_json() {
            Ok(text) => {
                println!("{text}");
                return ExitCode::SUCCESS;
            }
            Err(e) => {
                eprintln!("cannot render the OpenAPI document: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    if let Some(Command::Healthcheck { timeout_ms }) = settings.command {
        let target = coax::server::healthcheck_target(settings.server.bind);
        return match coax::server::healthcheck(target, Duration::from_millis(timeout_ms)).await {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("{e}");
                ExitCode::FAILURE
            }
        };
    }
    let server = settings.server;
    coax::server::init_logging(server.log_format, server.log_level);

    let app = match Application::build(&server).await {
        Ok(app) => app,
        Err(e) => {
            tracing::error!(error = %e, bind = %server.bind, "cannot start");
            return ExitCode::FAILURE;
        }
    };
    match app.local_addr() {
        Ok(addr) => tracing::info!(%addr, store = %server.store, "listening"),
        Err(e) => tracing::warn!(error = %e, "listening on an unknown address"),
    }
    if let Err(e) = app.run().await {
        tracing::error!(error = %e, "server failed");
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}
