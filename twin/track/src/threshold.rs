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
    let mut rows = Rows::new(img, r);
    let mut cols = vec![0u16; w + 2 * r];
    for dy in -(r as isize)..=r as isize {
        for (c, p) in cols.iter_mut().zip(rows.padded(dy)) {
            *c += u16::from(*p);
        }
    }
    let mut sums = vec![0u16; w];
    for y in 0..h {
        for x in 0..w {
            let mut s = 0u16;
            for c in &cols[x..x + K] {
                s += c;
            }
            sums[x] = s;
        }
        let src = rows.row(y as isize);
        let (dark, bright) = (
            &mut dark[y * w..(y + 1) * w],
            &mut bright[y * w..(y + 1) * w],
        );
        for x in 0..w {
            let (s, p) = (sums[x], u16::from(src[x]));
            dark[x] = if s + half_down >= d * (p + least16) {
                255
            } else {
                0
            };
            let up = (p + 1).saturating_sub(least16);
            bright[x] = if s + half_up <= d * up { 255 } else { 0 };
        }
        if y + 1 < h {
            for (c, p) in cols.iter_mut().zip(rows.padded((y + r + 1) as isize)) {
                *c += u16::from(*p);
            }
            for (c, p) in cols.iter_mut().zip(rows.padded(y as isize - r as isize)) {
                *c -= u16::from(*p);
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
pub fn drop_specks(bin: &mut [u8], width: usize, height: usize) {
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
            for (((t, a), b), c) in three.iter_mut().zip(row(k - 1)).zip(row(k)).zip(row(k + 1)) {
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
