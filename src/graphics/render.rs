//! SVG to PNG with resvg and a system sans-serif font, loaded once per process.

use std::path::Path;
use std::sync::{Arc, OnceLock};

use resvg::usvg::{self, fontdb};

use super::FigureError;

/// Families tried for `sans-serif`, in order (DejaVu is Debian's `fonts-dejavu-core`).
const SANS_FAMILIES: [&str; 6] = [
    "DejaVu Sans",
    "Liberation Sans",
    "Noto Sans",
    "Arial",
    "Helvetica",
    "FreeSans",
];

/// Site variable naming an extra directory of font files.
pub const FONT_DIR_ENV: &str = "LBMPC_FONT_DIR";

fn font_database() -> Result<Arc<fontdb::Database>, FigureError> {
    static DB: OnceLock<Result<Arc<fontdb::Database>, String>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = fontdb::Database::new();
        db.load_system_fonts();
        if let Some(dir) = std::env::var_os(FONT_DIR_ENV) {
            db.load_fonts_dir(dir);
        }
        let families: Vec<String> = db
            .faces()
            .flat_map(|f| f.families.iter().map(|(name, _)| name.clone()))
            .collect();
        let chosen = SANS_FAMILIES
            .iter()
            .find(|want| families.iter().any(|f| f == *want))
            .map(|s| s.to_string())
            .or_else(|| families.first().cloned())
            .ok_or_else(|| {
                format!(
                    "no font found for the figures' text (install Debian's fonts-dejavu-core, \
                     or point {FONT_DIR_ENV} at a directory of .ttf files)"
                )
            })?;
        db.set_sans_serif_family(chosen);
        Ok(Arc::new(db))
    })
    .clone()
    .map_err(FigureError::NoFont)
}

/// Rasterises `svg` at its own size and writes it to `path` as PNG.
pub fn svg_to_png(svg: &str, path: &Path) -> Result<(), FigureError> {
    let options = usvg::Options {
        fontdb: font_database()?,
        font_family: "sans-serif".into(),
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg, &options)
        .map_err(|e| FigureError::draw(path, format!("parsing the SVG: {e}")))?;
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| FigureError::draw(path, "empty canvas"))?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    let png = pixmap
        .encode_png()
        .map_err(|e| FigureError::draw(path, format!("encoding PNG: {e}")))?;
    std::fs::write(path, png).map_err(|source| FigureError::Io {
        path: path.to_path_buf(),
        source,
    })
}
