//! PNG copies of the SVG figures: the SVG document rendered by `resvg` (pure Rust),
//! its text in a font shipped inside a crate (`epaint_default_fonts`' Ubuntu), never
//! one of the machine's, so a PNG is the same wherever it is made and needs no
//! system fonts.

use std::sync::{Arc, OnceLock};

use resvg::{tiny_skia, usvg};

use crate::plot::PlotError;

/// The parser options, with the one font as every generic family (plotters writes
/// `font-family="sans-serif"`); built once.
fn options() -> &'static usvg::Options<'static> {
    static OPTIONS: OnceLock<usvg::Options<'static>> = OnceLock::new();
    OPTIONS.get_or_init(|| {
        let mut fonts = usvg::fontdb::Database::new();
        fonts.load_font_data(epaint_default_fonts::UBUNTU_LIGHT.to_vec());
        let family = fonts
            .faces()
            .next()
            .and_then(|face| face.families.first())
            .map(|(name, _)| name.clone())
            .unwrap_or_default();
        fonts.set_sans_serif_family(family.clone());
        fonts.set_serif_family(family.clone());
        fonts.set_monospace_family(family);
        usvg::Options {
            fontdb: Arc::new(fonts),
            ..usvg::Options::default()
        }
    })
}

/// `svg` rendered at its own size as a PNG file's bytes.
pub fn svg_to_png(svg: &str) -> Result<Vec<u8>, PlotError> {
    let tree = usvg::Tree::from_str(svg, options())
        .map_err(|e| PlotError(format!("png: the SVG does not parse: {e}")))?;
    let size = tree.size().to_int_size();
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| PlotError(format!("png: no image of {size:?}")))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
    pixmap
        .encode_png()
        .map_err(|e| PlotError(format!("png: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counts the pixels darker than light grey.
    fn dark_pixels(png: &[u8]) -> usize {
        let pixmap = tiny_skia::Pixmap::decode_png(png).unwrap();
        pixmap
            .pixels()
            .iter()
            .filter(|p| p.red() < 128 && p.green() < 128 && p.blue() < 128)
            .count()
    }

    #[test]
    fn an_svg_becomes_a_png_of_its_size_with_its_text_drawn() {
        let with_text = r#"<svg xmlns="http://www.w3.org/2000/svg" width="200" height="50">
            <text x="10" y="35" font-family="sans-serif" font-size="30" fill="black">Coax 42</text></svg>"#;
        let png = svg_to_png(with_text).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let pixmap = tiny_skia::Pixmap::decode_png(&png).unwrap();
        assert_eq!((pixmap.width(), pixmap.height()), (200, 50));
        // The text is drawn (the font is found without any system font).
        assert!(dark_pixels(&png) > 100, "no text drawn");
        let empty = with_text.replace("Coax 42", "");
        assert_eq!(dark_pixels(&svg_to_png(&empty).unwrap()), 0);
    }

    #[test]
    fn a_broken_svg_is_an_error() {
        assert!(svg_to_png("<svg").is_err());
    }
}
