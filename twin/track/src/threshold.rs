//! The full search's two thresholds in one pass: the pixels darker than their local mean by
//! a margin (OpenCV's inverted adaptive threshold, `ADAPTIVE_THRESH_MEAN_C`, one window)
//! and those brighter by as much (the same threshold of the negative image: a marker's white
//! quiet zone), from one box sum per pixel.
//!
//! The mean is OpenCV's: the `k x k` box sum (edges replicated) divided by `k^2` and rounded
//! to the nearest grey level (`cv::boxFilter` on 8-bit images; `k^2` is odd, so no sum lies
//! halfway), then compared with the pixel in integers. The box sums are running column sums
//! (one row added and one taken away per row) and, per row, the `k` neighbouring column
//! sums added in registers. Windows up to 11 (the default is 7) take a fast path: sums in 16
//! bits and the rounded mean compared with the pixel without a division (see
//! `sweep_fast`); others a plain one. OpenCV's box filter,
//! subtraction and threshold took about twice as long (its 8-bit box filter alone about
//! 0.8 ms of CPU a 1280 x 720 frame, more than the frame's Gaussian smoothing).

/// An 8-bit grey image: `height` rows of `width` pixels, `step` bytes apart.
#[derive(Debug, Clone, Copy)]
pub struct Plane<'a> {
    pub data: &'a [u8],
    pub width: usize,
    pub height: usize,
    pub step: usize,
}

/// Into `dark` and `bright` (each `width x height` bytes, row-major, no padding): 255 where
/// the pixel is at least `least` grey levels below (`dark`) or above (`bright`) the mean of
/// the `window x window` box around it, 0 elsewhere. `window` is odd.
pub fn dark_and_bright(
    img: &Plane<'_>,
    window: usize,
    least: u8,
    dark: &mut [u8],
    bright: &mut [u8],
) {
    assert!(window % 2 == 1, "the threshold window is odd");
    let (w, h) = (img.width, img.height);
    assert!(dark.len() == w * h && bright.len() == w * h);
    if w == 0 || h == 0 {
        return;
    }
    match window {
        3 => sweep_fast::<3>(img, least, dark, bright),
        5 => sweep_fast::<5>(img, least, dark, bright),
        7 => sweep_fast::<7>(img, least, dark, bright),
        9 => sweep_fast::<9>(img, least, dark, bright),
        11 => sweep_fast::<11>(img, least, dark, bright),
        _ => sweep(img, window, least, dark, bright),
    }
}

/// One row's thresholds from its mean: `dark`, `bright` and `src` are the row.
#[inline(always)]
fn compare(mean: &[u8], src: &[u8], least: u8, dark: &mut [u8], bright: &mut [u8]) {
    for x in 0..mean.len() {
        let (m, p) = (mean[x], src[x]);
        dark[x] = if m >= p && m - p >= least { 255 } else { 0 };
        bright[x] = if p >= m && p - m >= least { 255 } else { 0 };
    }
}

/// The rows of `img`, edges replicated: row `y` clamped into the image, its `r` pixels
/// beyond each end copies of the end's.
struct Rows<'a> {
    img: &'a Plane<'a>,
    r: usize,
    pad: Vec<u8>,
}

impl<'a> Rows<'a> {
    fn new(img: &'a Plane<'a>, r: usize) -> Rows<'a> {
        Rows {
            img,
            r,
            pad: vec![0; img.width + 2 * r],
        }
    }

    fn row(&self, y: isize) -> &'a [u8] {
        let y = y.clamp(0, self.img.height as isize - 1) as usize;
        let start = y * self.img.step;
        &self.img.data[start..start + self.img.width]
    }

    fn padded(&mut self, y: isize) -> &[u8] {
        let (src, r, w) = (self.row(y), self.r, self.img.width);
        self.pad[..r].fill(src[0]);
        self.pad[r..r + w].copy_from_slice(src);
        self.pad[r + w..].fill(src[w - 1]);
        &self.pad
    }
}

/// Windows up to 11: sums in 16 bits (a box sum at most `121 * 255`), and no division: with
/// `d = k^2` odd, `round(S / d) - p >= least` is `S + (d - 1) / 2 >= d (p + least)` and
/// `p - round(S / d) >= least` is `S + (d + 1) / 2 <= d (p + 1 - least)`, every term
/// within 16 bits.
fn sweep_fast<const K: usize>(img: &Plane<'_>, least: u8, dark: &mut [u8], bright: &mut [u8]) {
    let (w, h) = (img.width, img.height);
    let r = K / 2;
    let d = (K * K) as u16;
    let (half_down, half_up) = ((d - 1) / 2, d.div_ceil(2));
    let least16 = u16::from(least);
    let (mut rows, mut leaving) = (Rows::new(img, r), Rows::new(img, r));
    let mut cols = vec![0u16; w + 2 * r];
    for dy in -(r as isize)..=r as isize {
        for (c, p) in cols.iter_mut().zip(rows.padded(dy)) {
            *c += u16::from(*p);
        }
    }
    for y in 0..h {
        let src = rows.row(y as isize);
        let (dark, bright) = (
            &mut dark[y * w..(y + 1) * w],
            &mut bright[y * w..(y + 1) * w],
        );
        // The next row's column sums written behind the window as it moves (column x is
        // last read by pixel x): one pass a row, each sum read once from memory.
        let last = y + 1 == h;
        let entering = rows.padded((y + r + 1) as isize);
        let leaving = leaving.padded(y as isize - r as isize);
        for x in 0..w {
            let mut s = 0u16;
            for c in &cols[x..x + K] {
                s += c;
            }
            let p = u16::from(src[x]);
            dark[x] = if s + half_down >= d * (p + least16) {
                255
            } else {
                0
            };
            let up = (p + 1).saturating_sub(least16);
            bright[x] = if s + half_up <= d * up { 255 } else { 0 };
            if !last {
                cols[x] = cols[x] + u16::from(entering[x]) - u16::from(leaving[x]);
            }
        }
        if !last {
            for x in w..w + 2 * r {
                cols[x] = cols[x] + u16::from(entering[x]) - u16::from(leaving[x]);
            }
        }
    }
}

/// Any odd window: sums in 32 bits, the division rounded in integers.
fn sweep(img: &Plane<'_>, window: usize, least: u8, dark: &mut [u8], bright: &mut [u8]) {
    let (w, h) = (img.width, img.height);
    let r = window / 2;
    let d = (window * window) as u32;
    let mut rows = Rows::new(img, r);
    let mut cols = vec![0u32; w + 2 * r];
    for dy in -(r as isize)..=r as isize {
        for (c, p) in cols.iter_mut().zip(rows.padded(dy)) {
            *c += u32::from(*p);
        }
    }
    let mut mean = vec![0u8; w];
    for y in 0..h {
        let mut s: u32 = cols[..window].iter().sum();
        for x in 0..w {
            if x > 0 {
                s = s + cols[x + window - 1] - cols[x - 1];
            }
            mean[x] = ((2 * s + d) / (2 * d)) as u8;
        }
        let out = y * w..(y + 1) * w;
        compare(
            &mean,
            rows.row(y as isize),
            least,
            &mut dark[out.clone()],
            &mut bright[out],
        );
        if y + 1 < h {
            for (c, p) in cols.iter_mut().zip(rows.padded((y + r + 1) as isize)) {
                *c += u32::from(*p);
            }
            for (c, p) in cols.iter_mut().zip(rows.padded(y as isize - r as isize)) {
                *c -= u32::from(*p);
            }
        }
    }
}

/// Clears, in a binary image (`width x height` bytes, 0 or 255, row-major), the
/// 8-connected components that lie within a 3 x 3 block whose ring at distance 2 (the
/// border of the 5 x 5 block around it) is empty: every pixel of such a 3 x 3 block (the
/// pixels within 2 of the image's edge are left as they are). Nothing else changes: such a
/// component is at least 2 pixels from every other, and its traced contour has at most 16
/// points (a contour visits a pixel at most twice), shorter than any outline a full search
/// of a frame 1134 px or more across keeps. Under noise most of a binary's components are
/// such specks (1481 of a noisy 1280 x 720 frame's 1689 dark contours), and
/// `findContours` traces and returns every one.
///
/// Row by row, in place: the rings of row y + 1 are read after rows up to y - 1 have been
/// cleared, which is as safe: a ring emptied only by cleared specks still certifies that
/// whatever is left in its block lies within the block.
///
/// On the rows packed 64 pixels a word (a pixel is set where its byte is not 0): the
/// rings' ORs are a few shifts a word, where on the bytes they were five passes a row
/// (about 4 instructions a pixel, now about 1: each row packed once, and the bytes
/// touched only where a speck is cleared).
pub fn drop_specks(bin: &mut [u8], width: usize, height: usize) {
    let (w, h) = (width, height);
    assert_eq!(bin.len(), w * h);
    if w < 7 || h < 7 {
        return;
    }
    let words = w.div_ceil(64);
    // Rows y - 1 ..= y + 3 are read at row y: a ring of 8 packed rows (slot r % 8).
    let mut packed = vec![0u64; 8 * words];
    // `isolated` of rows k (slot k % 3): set where the ring around the position is empty,
    // positions 3 .. w - 3 (so that the blocks cleared stay 2 from the edge).
    let mut isolated = vec![0u64; 3 * words];
    let inner3 = span_mask(3, w - 3, words);
    let inner2 = span_mask(2, w - 2, words);
    // Rows whose neighbouring pixels are read have a zero word either side (word i at
    // i + 1): the shifts need no test at the row's ends.
    let (mut both, mut three, mut clear) = (
        vec![0u64; words + 2],
        vec![0u64; words + 2],
        vec![0u64; words + 2],
    );
    let (mut ends, mut wide) = (vec![0u64; words], vec![0u64; words]);
    for r in 0..5.min(h) {
        pack_row(
            &bin[r * w..(r + 1) * w],
            &mut packed[(r % 8) * words..(r % 8 + 1) * words],
        );
    }
    let slot = |r: usize| (r % 8) * words..(r % 8 + 1) * words;
    for y in 2..h - 2 {
        let k = y + 1;
        if k + 2 < h && k + 2 >= 5 {
            pack_row(&bin[(k + 2) * w..(k + 3) * w], &mut packed[slot(k + 2)]);
        }
        let at = (k % 3) * words..(k % 3 + 1) * words;
        if (3..h - 3).contains(&k) {
            // The ring's top and bottom rows at once (the OR of the two rows' ORs of 5 is
            // the OR of 5 of their OR), then its sides.
            let (a, b) = (&packed[slot(k - 2)], &packed[slot(k + 2)]);
            for ((t, a), b) in both[1..=words].iter_mut().zip(a).zip(b) {
                *t = a | b;
            }
            or5(&both, &mut ends);
            let (a, b, c) = (&packed[slot(k - 1)], &packed[slot(k)], &packed[slot(k + 1)]);
            for (((t, a), b), c) in three[1..=words].iter_mut().zip(a).zip(b).zip(c) {
                *t = a | b | c;
            }
            for (i, o) in isolated[at].iter_mut().enumerate() {
                let (l, r) = (shifted_up(&three, i, 2), shifted_down(&three, i, 2));
                *o = !(ends[i] | l | r) & inner3[i];
            }
        } else {
            isolated[at].fill(0);
        }
        // Row y cleared where a position within 1 of it is isolated.
        let iso = |r: usize, i: usize| isolated[(r % 3) * words + i];
        for (i, c) in clear[1..=words].iter_mut().enumerate() {
            *c = iso(y - 1, i) | iso(y, i) | iso(y + 1, i);
        }
        for (i, o) in wide.iter_mut().enumerate() {
            *o = (clear[i + 1] | shifted_up(&clear, i, 1) | shifted_down(&clear, i, 1)) & inner2[i];
        }
        let row = &mut bin[y * w..(y + 1) * w];
        for (i, (&gone, p)) in wide.iter().zip(&mut packed[slot(y)]).enumerate() {
            // Only the set pixels change (the ring is empty around most of a frame).
            let mut m = gone & *p;
            *p &= !gone;
            while m != 0 {
                row[64 * i + m.trailing_zeros() as usize] = 0;
                m &= m - 1;
            }
        }
    }
}

/// Bits `from..to` of a row of `words` words.
fn span_mask(from: usize, to: usize, words: usize) -> Vec<u64> {
    (0..words)
        .map(|i| {
            let bit = |x: usize| x.clamp(64 * i, 64 * (i + 1)) - 64 * i;
            let (a, b) = (bit(from), bit(to));
            if a >= b {
                0
            } else {
                (u64::MAX >> (64 - (b - a))) << a
            }
        })
        .collect()
}

/// A row of bytes (0 or 255) packed into `out`, pixel `x` at bit `x % 64` of word `x / 64`,
/// set where its byte's top bit is (eight bytes at a time: their eight top bits gathered by
/// one multiplication).
fn pack_row(row: &[u8], out: &mut [u64]) {
    const TOP: u64 = 0x8080_8080_8080_8080;
    // Byte i's top bit (at 8 i + 7) lands at bit 56 + i.
    const GATHER: u64 = 0x0002_0408_1020_4081;
    let eight = |c: &[u8]| {
        let v = u64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]);
        (v & TOP).wrapping_mul(GATHER) >> 56
    };
    let mut words = row.chunks_exact(64);
    for (o, c) in out.iter_mut().zip(words.by_ref()) {
        let mut word = 0;
        for (k, c) in c.chunks_exact(8).enumerate() {
            word |= eight(c) << (8 * k);
        }
        *o = word;
    }
    let rest = words.remainder();
    if let Some(o) = out.get_mut(row.len() / 64) {
        let mut word = 0;
        for (x, &p) in rest.iter().enumerate() {
            word |= u64::from(p >> 7) << x;
        }
        *o = word;
    }
}

/// Word `i` of the row `bits` (word `i` at `i + 1`, zero words either side) moved `by`
/// pixels right (pixel `x - by` at `x`), `by` in 1..64.
#[inline(always)]
fn shifted_up(bits: &[u64], i: usize, by: u32) -> u64 {
    bits[i + 1] << by | bits[i] >> (64 - by)
}

/// Word `i` of the row `bits` (as [`shifted_up`]'s) moved `by` pixels left (pixel `x +
/// by` at `x`), `by` in 1..64.
#[inline(always)]
fn shifted_down(bits: &[u64], i: usize, by: u32) -> u64 {
    bits[i + 1] >> by | bits[i + 2] << (64 - by)
}

/// `out` = the OR of pixels `x - 2 ..= x + 2` of `bits` (as [`shifted_up`]'s) at each `x`.
fn or5(bits: &[u64], out: &mut [u64]) {
    for (i, o) in out.iter_mut().enumerate() {
        *o = bits[i + 1]
            | shifted_up(bits, i, 1)
            | shifted_up(bits, i, 2)
            | shifted_down(bits, i, 1)
            | shifted_down(bits, i, 2);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The clearing on the bytes, pass by pass, as it was first written: the reference.
    fn drop_specks_bytes(bin: &mut [u8], width: usize, height: usize) {
        let (w, h) = (width, height);
        assert_eq!(bin.len(), w * h);
        if w < 7 || h < 7 {
            return;
        }
        let n = w - 6;
        // `isolated` of rows k (slot k % 3): 255 where the ring around the position is empty,
        // positions 3 .. size - 3 (so that the blocks cleared stay 2 from the edge).
        let mut isolated = vec![0u8; 3 * w];
        let (mut five_up, mut five_down) = (vec![0u8; n], vec![0u8; n]);
        let mut three = vec![0u8; w];
        let mut clear = vec![0u8; w];
        for y in 2..h - 2 {
            let k = y + 1;
            let out = &mut isolated[(k % 3) * w..(k % 3 + 1) * w];
            out.fill(0);
            if (3..h - 3).contains(&k) {
                let row = |r: usize| &bin[r * w..(r + 1) * w];
                for (target, r) in [(&mut five_up, row(k - 2)), (&mut five_down, row(k + 2))] {
                    let (a, b, c, d, e) = (&r[1..], &r[2..], &r[3..], &r[4..], &r[5..]);
                    for (((((o, a), b), c), d), e) in
                        target.iter_mut().zip(a).zip(b).zip(c).zip(d).zip(e)
                    {
                        *o = a | b | c | d | e;
                    }
                }
                for (((t, a), b), c) in three.iter_mut().zip(row(k - 1)).zip(row(k)).zip(row(k + 1))
                {
                    *t = a | b | c;
                }
                let (left, right) = (&three[1..1 + n], &three[5..5 + n]);
                for ((((o, u), d), l), r) in out[3..3 + n]
                    .iter_mut()
                    .zip(&five_up)
                    .zip(&five_down)
                    .zip(left)
                    .zip(right)
                {
                    *o = !(u | d | l | r);
                }
            }
            // Row y cleared where a position within 1 of it is isolated.
            let slot = |r: usize| &isolated[(r % 3) * w..(r % 3 + 1) * w];
            for (((t, a), b), c) in clear
                .iter_mut()
                .zip(slot(y - 1))
                .zip(slot(y))
                .zip(slot(y + 1))
            {
                *t = a | b | c;
            }
            let m = w - 4;
            let (a, b, c) = (&clear[1..1 + m], &clear[2..2 + m], &clear[3..3 + m]);
            for (((p, a), b), c) in bin[y * w + 2..y * w + 2 + m]
                .iter_mut()
                .zip(a)
                .zip(b)
                .zip(c)
            {
                *p &= !(a | b | c);
            }
        }
    }

    #[test]
    fn the_packed_clearing_is_the_bytes_clearing() {
        // Random binaries (sparse specks, dense blobs), widths across and off the words.
        let mut state = 77_u32;
        let mut next = || {
            state = state.wrapping_mul(1_103_515_245).wrapping_add(12_345);
            state >> 16
        };
        for (w, h) in [(7, 7), (13, 9), (64, 20), (65, 31), (130, 40), (1280, 24)] {
            for density in [2u32, 10, 40] {
                let bin: Vec<u8> = (0..w * h)
                    .map(|_| if next() % 100 < density { 255 } else { 0 })
                    .collect();
                let (mut a, mut b) = (bin.clone(), bin);
                drop_specks(&mut a, w, h);
                drop_specks_bytes(&mut b, w, h);
                assert_eq!(a, b, "{w} x {h}, {density} %");
            }
        }
    }
}
