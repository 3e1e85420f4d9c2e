//! `hubwatch-classifier`: bolt status from the impedance sweeps (see
//! `hubwatch::services::classifier`).

fn main() -> std::process::ExitCode {
    hubwatch::services::service_main(
        "hubwatch-classifier",
        "classifier",
        hubwatch::services::classifier::run,
    )
}
