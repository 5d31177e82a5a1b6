//! Text: printable ASCII of the bundled DejaVu Sans Mono Bold (`assets/`, Bitstream Vera
//! licence) rasterized once with `ab_glyph` into an R8 atlas, at the exact pixel sizes used,
//! so glyphs map 1:1 onto pixels.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};

use crate::error::{RenderError, Result};
use crate::scene::Color;
use crate::shapes::ShapeList;

const FONT_TTF: &[u8] = include_bytes!("../assets/DejaVuSansMono-Bold.ttf");
const FIRST: u8 = b' ';
const LAST: u8 = b'~';
const ATLAS_WIDTH_PX: u32 = 1024;

#[derive(Debug, Clone, Copy, Default)]
struct GlyphInfo {
    /// Atlas texel rectangle [x0, y0, x1, y1].
    texels: [u32; 4],
    /// Offset of the bitmap's top-left from the pen position on the baseline.
    offset_px: [f64; 2],
    advance_px: f64,
}

/// One rasterized size.
#[derive(Debug, Clone)]
pub struct FontFace {
    glyphs: Vec<GlyphInfo>,
    pub ascent_px: f64,
    pub line_height_px: f64,
}

/// The atlas image and the sizes packed in it.
#[derive(Debug, Clone)]
pub struct FontAtlas {
    pub width_px: u32,
    pub height_px: u32,
    /// One coverage byte per texel, rows tightly packed.
    pub coverage: Vec<u8>,
    pub faces: Vec<FontFace>,
}

impl FontAtlas {
    /// Rasterizes every printable ASCII glyph at each of `sizes_px` (em height in pixels).
    pub fn new(sizes_px: &[f32]) -> Result<FontAtlas> {
        let font = FontRef::try_from_slice(FONT_TTF).map_err(|e| RenderError::InvalidScene {
            field: "font".into(),
            reason: e.to_string(),
        })?;
        let mut coverage = Vec::new();
        let mut faces = Vec::new();
        let (mut x, mut y, mut shelf) = (1u32, 1u32, 0u32);
        for &size in sizes_px {
            let scale = PxScale::from(size);
            let scaled = font.as_scaled(scale);
            let mut glyphs = Vec::new();
            for ch in FIRST..=LAST {
                let id = scaled.glyph_id(char::from(ch));
                let mut info = GlyphInfo {
                    advance_px: f64::from(scaled.h_advance(id)),
                    ..GlyphInfo::default()
                };
                if let Some(outline) =
                    font.outline_glyph(id.with_scale_and_position(scale, point(0.0, 0.0)))
                {
                    let b = outline.px_bounds();
                    let (w, h) = (b.width() as u32, b.height() as u32);
                    if x + w + 1 > ATLAS_WIDTH_PX {
                        x = 1;
                        y += shelf + 1;
                        shelf = 0;
                    }
                    let rows_needed = ((y + h + 1) * ATLAS_WIDTH_PX) as usize;
                    if coverage.len() < rows_needed {
                        coverage.resize(rows_needed, 0);
                    }
                    outline.draw(|gx, gy, c| {
                        let i = ((y + gy) * ATLAS_WIDTH_PX + x + gx) as usize;
                        if let Some(t) = coverage.get_mut(i) {
                            *t = (c.clamp(0.0, 1.0) * 255.0).round() as u8;
                        }
                    });
                    info.texels = [x, y, x + w, y + h];
                    info.offset_px = [f64::from(b.min.x), f64::from(b.min.y)];
                    x += w + 1;
                    shelf = shelf.max(h);
                }
                glyphs.push(info);
            }
            faces.push(FontFace {
                glyphs,
                ascent_px: f64::from(scaled.ascent()),
                line_height_px: f64::from(scaled.height()),
            });
        }
        let height_px = (y + shelf + 2).max(1);
        coverage.resize((height_px * ATLAS_WIDTH_PX) as usize, 0);
        Ok(FontAtlas {
            width_px: ATLAS_WIDTH_PX,
            height_px,
            coverage,
            faces,
        })
    }

    /// Width of `text` in face `face`, pixels (unknown characters count as '?').
    #[must_use]
    pub fn text_width_px(&self, face: usize, text: &str) -> f64 {
        let Some(f) = self.faces.get(face) else {
            return 0.0;
        };
        text.bytes()
            .map(|b| f.glyphs[glyph_index(b)].advance_px)
            .sum()
    }

    /// Pushes glyph quads for `text` with its top-left at `top_left_px` (screen layer).
    pub fn push_text(
        &self,
        out: &mut ShapeList,
        face: usize,
        top_left_px: [f64; 2],
        text: &str,
        color: Color,
    ) {
        let Some(f) = self.faces.get(face) else {
            return;
        };
        let baseline = (top_left_px[1] + f.ascent_px).round();
        let mut pen = top_left_px[0].round();
        let (w, h) = (f64::from(self.width_px), f64::from(self.height_px));
        for b in text.bytes() {
            let g = &f.glyphs[glyph_index(b)];
            let [x0, y0, x1, y1] = g.texels;
            if x1 > x0 && y1 > y0 {
                // Pixel edges sit at integer - 0.5 in the OpenCV pixel convention.
                let tl = [
                    pen + g.offset_px[0].round() - 0.5,
                    baseline + g.offset_px[1].round() - 0.5,
                ];
                let size = [f64::from(x1 - x0), f64::from(y1 - y0)];
                let uv = [
                    (f64::from(x0) / w) as f32,
                    (f64::from(y0) / h) as f32,
                    (f64::from(x1) / w) as f32,
                    (f64::from(y1) / h) as f32,
                ];
                out.glyph(tl, size, uv, color);
            }
            pen += g.advance_px;
        }
    }
}

fn glyph_index(b: u8) -> usize {
    if (FIRST..=LAST).contains(&b) {
        usize::from(b - FIRST)
    } else {
        usize::from(b'?' - FIRST)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atlas_has_ink_for_digits() {
        let atlas = FontAtlas::new(&[15.0, 24.0]).unwrap();
        assert_eq!(atlas.faces.len(), 2);
        let g = atlas.faces[1].glyphs[glyph_index(b'8')];
        let [x0, y0, x1, y1] = g.texels;
        assert!(x1 - x0 >= 8 && y1 - y0 >= 12, "{:?}", g.texels);
        let ink: u32 = (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (y, x)))
            .map(|(y, x)| u32::from(atlas.coverage[(y * atlas.width_px + x) as usize]))
            .sum();
        assert!(ink > 255 * 20);
        // Monospace: every glyph advances the same.
        assert_eq!(atlas.text_width_px(0, "00"), atlas.text_width_px(0, "i1"));
    }
}
