//! PNG output: the plot's SVG rendered by resvg (the same picture as the .svg file), text set
//! in a sans-serif face found among the system fonts.

use super::PlotError;
use resvg::{tiny_skia, usvg};

/// Faces tried, in order, for the plots' `sans-serif` text.
const SANS_FACES: [&str; 6] = [
    "DejaVu Sans",
    "Liberation Sans",
    "Noto Sans",
    "FreeSans",
    "Arial",
    "Helvetica",
];

/// Renders `svg` at `scale` × its own size onto white.
pub fn render(svg: &str, scale: f32) -> Result<tiny_skia::Pixmap, PlotError> {
    let mut opt = usvg::Options::default();
    let db = opt.fontdb_mut();
    db.load_system_fonts();
    if db.is_empty() {
        return Err(PlotError::NoFonts);
    }
    let families: Vec<String> = db
        .faces()
        .flat_map(|f| f.families.iter().map(|(name, _)| name.clone()))
        .collect();
    let sans = SANS_FACES
        .iter()
        .find(|want| families.iter().any(|f| f == *want))
        .map(|s| s.to_string())
        .or_else(|| families.first().cloned())
        .ok_or(PlotError::NoFonts)?;
    db.set_sans_serif_family(sans);
    let tree = usvg::Tree::from_str(svg, &opt).map_err(|e| PlotError::Render(e.to_string()))?;
    let size = tree.size();
    let (w, h) = (
        (size.width() * scale).ceil() as u32,
        (size.height() * scale).ceil() as u32,
    );
    let mut pix = tiny_skia::Pixmap::new(w, h)
        .ok_or_else(|| PlotError::Render(format!("cannot allocate a {w} × {h} image")))?;
    pix.fill(tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(scale, scale),
        &mut pix.as_mut(),
    );
    Ok(pix)
}

/// `svg` as PNG bytes at twice its size (sharp on high-density screens and in print).
pub fn svg_to_png(svg: &str) -> Result<Vec<u8>, PlotError> {
    render(svg, 2.0)?
        .encode_png()
        .map_err(|e| PlotError::Render(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dark_pixels(p: &tiny_skia::Pixmap) -> usize {
        p.pixels().iter().filter(|c| c.red() < 128).count()
    }

    #[test]
    fn text_is_drawn() {
        // a text-only picture: without a usable font it would stay white
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="120" height="40"><text x="5" y="30" font-family="Helvetica, Arial, sans-serif" font-size="24">V_K 42</text></svg>"#;
        let p = render(svg, 1.0).unwrap();
        assert_eq!((p.width(), p.height()), (120, 40));
        assert!(
            dark_pixels(&p) > 100,
            "text not rendered: {} dark pixels",
            dark_pixels(&p)
        );
    }

    #[test]
    fn png_has_signature_and_size() {
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="50" height="30"><line x1="0" y1="0" x2="50" y2="30" stroke="black"/></svg>"#;
        let png = svg_to_png(svg).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        // IHDR: width and height, big-endian, at bytes 16..24
        let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
        let h = u32::from_be_bytes(png[20..24].try_into().unwrap());
        assert_eq!((w, h), (100, 60));
    }

    #[test]
    fn malformed_svg_is_an_error() {
        assert!(matches!(svg_to_png("<svg"), Err(PlotError::Render(_))));
    }
}
