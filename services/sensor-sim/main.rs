//! `hubwatch-sensor-sim`: simulated accelerometer and impedance analyser of one hub (see
//! `hubwatch::services::sensor_sim`).

fn main() -> std::process::ExitCode {
    hubwatch::services::service_main(
        "hubwatch-sensor-sim",
        "sensor-sim",
        hubwatch::services::sensor_sim::run,
    )
}
