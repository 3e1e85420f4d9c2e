//! Every file and environment format hubwatch reads or writes, in one place: what a line, a
//! record or a variable means, and the errors that name the path and position of what was
//! wrong (`path:line: what`). Commands and services call these; none of them parses by hand.
//!
//! One file per format; each area's engineer adds a `pub mod` line here.

pub mod cdr;
pub mod launch;
pub mod mcap;
#[cfg(test)]
pub mod props;
pub mod sniff;
pub mod sweep_csv;
pub mod tip_csv;
