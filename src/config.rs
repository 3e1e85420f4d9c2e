//! `hubwatch.toml`: schema, embedded default, validation with errors that name the key.
