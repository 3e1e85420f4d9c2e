//! `hubwatch-gateway`: this hub in the wind farm over Zenoh (see `hubwatch::fleet::gateway`).

fn main() -> std::process::ExitCode {
    hubwatch::services::service_main("hubwatch-gateway", "gateway", |env| {
        hubwatch::fleet::gateway::run(&env.cfg, &env.name, env.wait, env.restarts)
    })
}
