//! Shared plotting set-up for the PNG figures (`--plot DIR`): fonts and output helpers.
//!
//! plotters draws text through `ab_glyph`, which needs a font registered by name; we embed
//! DejaVu Sans (the `dejavu` crate) so figures render the same on any machine, with no system
//! fonts installed.

use std::sync::Once;

use plotters::style::FontStyle;

static FONTS: Once = Once::new();

/// Registers the embedded fonts under the family name `"sans-serif"` (once per process).
/// Call before drawing any text with plotters.
pub fn register_fonts() {
    FONTS.call_once(|| {
        // The bytes are a valid TTF shipped by the dejavu crate; a failure would only mean
        // text is not drawn, so it is not worth an error path.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Creates `dir` (and parents) if needed and returns the path of `name` inside it.
///
/// # Errors
/// When the directory cannot be created.
pub fn output_path(dir: &std::path::Path, name: &str) -> std::io::Result<std::path::PathBuf> {
    std::fs::create_dir_all(dir)?;
    Ok(dir.join(name))
}

pub mod bolts;
pub mod fleet;
pub mod tip;
