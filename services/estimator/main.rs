//! `hubwatch-estimator`: tip deflection from the accelerometer stream (see
//! `hubwatch::services::estimator`).

fn main() -> std::process::ExitCode {
    hubwatch::services::service_main(
        "hubwatch-estimator",
        "estimator",
        hubwatch::services::estimator::run,
    )
}
