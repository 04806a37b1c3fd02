//! A tiny built-in 5 × 7 bitmap font for the text of the episode pictures ([`crate::picture`]:
//! title bar and legend): digits, capital letters (lower case is drawn as upper case) and a little
//! punctuation. Built in so that frames need no font file or font library and stay
//! byte-for-byte deterministic. A character without a glyph is drawn as a question mark;
//! [`missing`] names them, so that a test can hold every text the pictures write to the font.

/// Glyph cell width in font pixels, including one column of spacing.
pub const ADVANCE: usize = 6;
/// Glyph height in font pixels.
pub const HEIGHT: usize = 7;

/// Drawn for a character without a glyph: a question mark.
const UNKNOWN: [u8; 7] = [0x0E, 0x11, 0x01, 0x02, 0x04, 0, 0x04];

/// Rows of `c`'s glyph, top first; bit 4 is the leftmost pixel. `None`: no glyph.
fn glyph(c: char) -> Option<[u8; 7]> {
    Some(match c.to_ascii_uppercase() {
        ' ' => [0; 7],
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        'A' => [0x0E, 0x11, 0x11, 0x11, 0x1F, 0x11, 0x11],
        'B' => [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
        'C' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'D' => [0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'F' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
        'G' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'H' => [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'I' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'M' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'P' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'Q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'R' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        'S' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        'T' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A],
        'X' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04],
        'Z' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
        '.' => [0, 0, 0, 0, 0, 0x0C, 0x0C],
        ',' => [0, 0, 0, 0, 0x0C, 0x04, 0x08],
        '\'' => [0x0C, 0x04, 0x08, 0, 0, 0, 0],
        '?' => UNKNOWN,
        ':' => [0, 0x0C, 0x0C, 0, 0x0C, 0x0C, 0],
        '-' => [0, 0, 0, 0x1F, 0, 0, 0],
        '=' => [0, 0, 0x1F, 0, 0x1F, 0, 0],
        '+' => [0, 0x04, 0x04, 0x1F, 0x04, 0x04, 0],
        '/' => [0, 0x01, 0x02, 0x04, 0x08, 0x10, 0],
        '(' => [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02],
        ')' => [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08],
        '%' => [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03],
        '_' => [0, 0, 0, 0, 0, 0, 0x1F],
        '<' => [0x02, 0x04, 0x08, 0x10, 0x08, 0x04, 0x02],
        '>' => [0x08, 0x04, 0x02, 0x01, 0x02, 0x04, 0x08],
        _ => return None,
    })
}

/// The characters of `text` that have no glyph (drawn as a question mark), in order, each once.
pub fn missing(text: &str) -> Vec<char> {
    let mut out = Vec::new();
    for c in text.chars() {
        if glyph(c).is_none() && !out.contains(&c) {
            out.push(c);
        }
    }
    out
}

/// Width in image pixels of `text` drawn at `zoom`.
pub fn width(text: &str, zoom: usize) -> usize {
    text.chars().count() * ADVANCE * zoom
}

/// Draws `text` into an indexed image `px` of width `w` with its top-left corner at (x, y),
/// each font pixel a `zoom × zoom` square of `colour`; pixels outside the image are skipped.
pub fn draw(px: &mut [u8], w: usize, x: usize, y: usize, text: &str, zoom: usize, colour: u8) {
    let h = px.len() / w.max(1);
    for (k, c) in text.chars().enumerate() {
        let rows = glyph(c).unwrap_or(UNKNOWN);
        for (r, bits) in rows.iter().enumerate() {
            for col in 0..5 {
                if bits & (0x10 >> col) == 0 {
                    continue;
                }
                let (x0, y0) = (x + (k * ADVANCE + col) * zoom, y + r * zoom);
                for yy in y0..(y0 + zoom).min(h) {
                    for xx in x0..(x0 + zoom).min(w) {
                        px[yy * w + xx] = colour;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_inside_the_image_only() {
        let (w, h) = (20, 9);
        let mut px = vec![0u8; w * h];
        draw(&mut px, w, 1, 1, "1a", 1, 7);
        // The stem of "1" is column 2 of its glyph, rows 0..7.
        assert!((0..7).all(|r| px[(1 + r) * w + 3] == 7));
        assert!(px.iter().filter(|&&p| p == 7).count() > 10);
        draw(&mut px, w, 15, 5, "WWW", 2, 9); // clipped, no panic
        assert_eq!(width("abc", 2), 36);
    }

    /// The pixels `text` sets, drawn alone at zoom 1.
    fn pixels(text: &str) -> Vec<u8> {
        let w = width(text, 1);
        let mut px = vec![0u8; w * HEIGHT];
        draw(&mut px, w, 0, 0, text, 1, 1);
        px
    }

    #[test]
    fn the_apostrophe_has_its_own_glyph() {
        assert_eq!(missing("UAV 0's own map"), Vec::<char>::new());
        let tick = pixels("'");
        assert_ne!(tick, pixels("?"));
        assert_ne!(tick, pixels(","));
        // A raised tick: ink in the top three rows only.
        assert!(tick[..3 * ADVANCE].contains(&1) && !tick[3 * ADVANCE..].contains(&1));
    }

    #[test]
    fn a_character_without_a_glyph_is_named_and_drawn_as_a_question_mark() {
        assert_eq!(missing("a×b×c~"), vec!['×', '~']);
        assert_eq!(pixels("×"), pixels("?"));
        assert_eq!(missing("?"), Vec::<char>::new());
    }
}
