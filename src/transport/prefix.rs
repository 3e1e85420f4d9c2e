//! The rule for an iceoryx2 prefix hubwatch accepts: short enough for socket paths, plain
//! characters, and never ending in a digit, so that the files of one prefix can never be
//! mistaken for those of a longer one (iceoryx2 appends decimal ids right after the prefix).

/// Longest prefix allowed: socket paths are root path + prefix + a 39-digit id + `.event`, and
/// must fit the 108 bytes of `sun_path` (14 + 32 + 39 + 6 = 91).
pub const PREFIX_MAX_LEN: usize = 32;

/// Why a prefix cannot be used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum PrefixError {
    /// The prefix is empty (every file of every set would match).
    #[error("it is empty")]
    Empty,
    /// The prefix is longer than [`PREFIX_MAX_LEN`].
    #[error("it has {len} characters; at most 32 are allowed (socket paths have a length limit)")]
    TooLong {
        /// Its length in bytes.
        len: usize,
    },
    /// A character outside `A–Z a–z 0–9 _`.
    #[error("character {ch:?} at position {at} is not one of A–Z, a–z, 0–9 and _")]
    BadChar {
        /// The character.
        ch: char,
        /// Its position (0-based, in characters).
        at: usize,
    },
    /// The last character is a digit: iceoryx2 appends decimal ids right after the prefix, so
    /// the files of `site1` and `site12` could not be told apart.
    #[error(
        "it ends with a digit, so its files could not be told from those of a longer prefix \
         (iceoryx2 appends decimal ids right after it); end it with a letter or _, e.g. `site1_`"
    )]
    EndsWithDigit,
}

/// Checks that `prefix` can be used as an iceoryx2 prefix whose files are unambiguous: 1–32
/// characters of `A–Z a–z 0–9 _`, not ending with a digit.
///
/// # Errors
/// The first rule it breaks, as a [`PrefixError`].
pub fn check_prefix(prefix: &str) -> Result<(), PrefixError> {
    if prefix.is_empty() {
        return Err(PrefixError::Empty);
    }
    if let Some((at, ch)) = prefix
        .chars()
        .enumerate()
        .find(|(_, c)| !(c.is_ascii_alphanumeric() || *c == '_'))
    {
        return Err(PrefixError::BadChar { ch, at });
    }
    if prefix.len() > PREFIX_MAX_LEN {
        return Err(PrefixError::TooLong { len: prefix.len() });
    }
    if prefix.ends_with(|c: char| c.is_ascii_digit()) {
        return Err(PrefixError::EndsWithDigit);
    }
    Ok(())
}
