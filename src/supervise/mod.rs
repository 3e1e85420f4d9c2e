//! The launcher behind `hubwatch up`: ordered start on readiness, restarts with backoff, shutdown ladder.
