//! A classical small-target detector for dark targets against the sky.
//!
//! 1. **Black top-hat**, `T = closing(I) − I`, with a square structuring
//!    element of side `2 R + 1` ([`DetectorOptions::structuring_radius_px`],
//!    default 7 × 7): the closing (dilation then erosion) fills every dark
//!    feature narrower than the element, so `T` is large on small dark
//!    targets and near zero on the sky gradient and on clouds, whose
//!    features are tens of pixels wide. The square element is separable:
//!    each of the dilation and erosion is a horizontal `1 × (2R+1)` pass then
//!    a vertical one (imageproc's [`grayscale_dilate`]/[`grayscale_erode`]
//!    with line masks), `4 (2R+1)` vectorisable row operations per pixel
//!    instead of `2 (2R+1)²`.
//! 2. **Robust threshold**: the mean `μ` and standard deviation `s` of `T`,
//!    σ-clipped at 3 s twice (so targets and clutter do not inflate them),
//!    from its 256-bin histogram. Seeds are pixels above `μ + k s`
//!    ([`DetectorOptions::threshold_k`], default 6); a blob grows over the
//!    8-connected pixels above `μ + k_h s`
//!    ([`DetectorOptions::hysteresis_k`], default 3.5), so a target's dim
//!    sub-pixel edges join its centroid and size. Both thresholds are at
//!    least [`DetectorOptions::min_threshold_grey`] (a noise-free frame has
//!    `s = 0`).
//! 3. **Connected components** of the grown mask (imageproc's
//!    [`connected_components`]) around each seed, strongest first: the
//!    labelling runs on a 49 × 49 px window about the seed, doubled while
//!    the seed's blob touches the window's edge, so its cost follows the
//!    seeds, not the frame.
//! 4. Per blob: the centroid weighted by `T` at the pixel centres, the area,
//!    the peak of `T` (the contrast, grey levels) and the extent: the
//!    largest of the blob's Feret diameter (over 8 directions) and its
//!    lengths along four axes after the **extension** below.
//!
//! **Extension (the size the range is read from).** A wing is thin, 0.02
//! of the span: a 10 m wing covers 0.22 of a pixel row at 1 km and 0.11 at
//! 2 km, and darkens its pixels by 3–8 grey levels (less when it straddles
//! two rows), below the growth threshold (μ + 3.5 s ≈ 15). Those pixels
//! never join the blob: seen head-on or quartering, the blob is the
//! fuselage alone, and its Feret diameter read the range from size
//! 1.3–1.6× long at 1–2 km. Each column of such a part is recovered by
//! summing `T − μ` across a band of 3 pixels centred on a line through the
//! blob's centroid: the band sum `B` carries the part's whole line density
//! λ (grey levels per pixel of length) wherever it falls in the band, while
//! its noise is only `σ_B ≈ √3 s` (5.5 grey levels measured on the default
//! sky against √3 s = 5.2: the closing correlates neighbours slightly).
//! From each end of the blob's projection on the line, the length steps
//! outwards one pixel at a time while `B > k_e √3 s`
//! ([`DetectorOptions::extension_k`], default `k_e` = 1). The lines are the
//! two principal axes of the blob's `T`-weighted second moments and the
//! image's row and column through the centroid (a compact head-on core has
//! no reliable principal axis, and the wings of a level aircraft seen by
//! the level camera lie along the row); the longest counts. The length
//! along a line is the span of the walked pixel centres plus one pixel's
//! width along it (as for the Feret diameter); a walk stops at the frame's
//! edge and after [`MAX_EXTENSION_PX`] steps. The centroid, area and box
//! stay the thresholded blob's.
//!
//! The threshold sets the trade-off, from the normal tail `q = 1 − Φ(k_e)`:
//! on a clean end a background column passes with probability `q` (0.16 at
//! `k_e` = 1, 0.175 measured), so the walk overruns by `q / (1 − q)` ≈
//! 0.19 px on average if the columns were independent (a geometric run;
//! 0.235 px measured, the closing's plateaus correlating neighbouring
//! columns), under ½ px over both ends — within the ±½ px of a
//! whole-pixel end (the longest of the four lines overruns more: a
//! one-pixel target measures 2.35 px on average instead of its √2, see
//! the tests); a part with λ = σ_B is followed with probability ½ per
//! column, one with λ = 2σ_B with 0.84. A lower `k_e` follows fainter parts
//! and overruns more (0.5: 0.58 px per end measured), a higher one the
//! reverse (2: 0.04 px).
//!
//! Remaining error of the extent (10 m target, all aspects, default
//! scene; the range it gives is discussed at
//! [`ImageCameraSensor::range_from_extent`](crate::pipeline::ImageCameraSensor::range_from_extent)):
//! whole-pixel ends (±½ px each) and the overrun above; parts with λ below
//! about σ_B (a 10 m wing seen head-on past ~2 km: λ ≈ 3.4 grey levels
//! against σ_B ≈ 5.5) are followed only part of the way, so the extent
//! still reads short there; and targets wider than the structuring element
//! in both directions (a 10 m aircraft inside ~300 m) show only their thin
//! parts, whose blobs can be fragments.
//!
//! For σ = 3 sensor noise the filtered image has μ ≈ 4.8 and s ≈ 3.0 grey
//! levels, so seeds need T ≥ 23: a target of 40 grey levels contrast is
//! found once it covers about half a pixel. (At k = 5, T ≥ 19.6, the
//! noise's own extremes, closing up to +3σ above a pixel at −4σ, gave
//! about one false alarm per 1280 × 720 frame.)

use std::collections::HashSet;

use image::imageops::crop_imm;
use image::{GrayImage, Luma};
use imageproc::contrast::{ThresholdType, threshold};
use imageproc::morphology::{Mask, grayscale_dilate, grayscale_erode};
use imageproc::region_labelling::{Connectivity, connected_components};

use crate::error::{VisionError, check_range, invalid};

/// Settings of [`detect`] (defaults in the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectorOptions {
    /// Half side of the square structuring element, px (3: 7 × 7): targets
    /// up to about this wide are enhanced whole; wider ones show only their
    /// thin parts (wings), as a real top-hat detector does.
    pub structuring_radius_px: u8,
    /// Seed threshold, in σ of the filtered image above its mean.
    pub threshold_k: f64,
    /// Growth (hysteresis) threshold, in σ above the mean; at most
    /// `threshold_k`.
    pub hysteresis_k: f64,
    /// Floor of both thresholds above the mean, grey levels.
    pub min_threshold_grey: f64,
    /// Threshold of the extension of a blob along its axes (see the
    /// module documentation), in σ of a 3-pixel band sum of the filtered
    /// image (`√3 s`), 0 to 100; `None`: no extension, the extent is the
    /// thresholded blob's Feret diameter.
    pub extension_k: Option<f64>,
    /// Keep at most this many blobs per frame (the strongest): a tracker fed
    /// hundreds of clutter blobs from a bad frame is no better off.
    pub max_detections: usize,
}

impl Default for DetectorOptions {
    fn default() -> Self {
        Self {
            structuring_radius_px: 3,
            threshold_k: 6.0,
            hysteresis_k: 3.5,
            min_threshold_grey: 6.0,
            extension_k: Some(1.0),
            max_detections: 16,
        }
    }
}

impl DetectorOptions {
    /// Checks every field against its domain.
    pub fn validate(&self) -> Result<(), VisionError> {
        if !(1..=50).contains(&self.structuring_radius_px) {
            return Err(invalid(
                "structuring_radius_px",
                format!("{}: must be in [1, 50] px", self.structuring_radius_px),
            ));
        }
        check_range("threshold_k", self.threshold_k, 0.5, 100.0)?;
        check_range("hysteresis_k", self.hysteresis_k, 0.0, self.threshold_k)?;
        check_range("min_threshold_grey", self.min_threshold_grey, 1.0, 254.0)?;
        if let Some(k) = self.extension_k {
            check_range("extension_k", k, 0.0, 100.0)?;
        }
        if self.max_detections == 0 {
            return Err(invalid("max_detections", "0: must be at least 1"));
        }
        Ok(())
    }
}

/// One blob found by [`detect`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    /// Centroid weighted by the top-hat response, (u, v) px (pixel centres
    /// at half-integers).
    pub centroid_px: (f64, f64),
    /// Largest extent of the target, px: the largest of the blob's Feret
    /// diameter (a single pixel is √2 px across its diagonal) and its
    /// lengths along its principal axes and the image's row and column once
    /// extended over the faint columns next to it (see the module
    /// documentation).
    pub extent_px: f64,
    /// Number of pixels in the blob.
    pub area_px: u32,
    /// Largest top-hat response in the blob, grey levels.
    pub peak_contrast: f64,
    /// Bounding box, (min u, min v, max u, max v) px, inclusive.
    pub bbox_px: (u32, u32, u32, u32),
}

/// What the threshold stage saw in one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameStatistics {
    /// σ-clipped mean of the top-hat image, grey levels.
    pub mean_grey: f64,
    /// Its σ-clipped standard deviation, grey levels.
    pub sigma_grey: f64,
    /// The seed threshold, grey levels.
    pub seed_threshold_grey: f64,
    /// The growth threshold, grey levels.
    pub grow_threshold_grey: f64,
}

/// Half side of the first window labelled around a seed, px: a 10 m
/// aircraft at 300 m fits; larger blobs double it until they do.
const INITIAL_WINDOW_HALF_PX: u32 = 24;

/// Most pixels a blob's extent is extended by at each end of each axis: a
/// wing 7× longer than a 10 px core fits, and noise alone never runs that
/// far (probability 0.18⁶⁴ at the default threshold).
pub const MAX_EXTENSION_PX: u32 = 64;

/// A horizontal (`1 × (2R+1)`) or vertical line mask.
fn line_mask(radius_px: u8, vertical: bool) -> Mask {
    let len = 2 * u32::from(radius_px) + 1;
    let (w, h) = if vertical { (1, len) } else { (len, 1) };
    let line = GrayImage::from_pixel(w, h, Luma([255]));
    let (cx, cy) = if vertical {
        (0, radius_px)
    } else {
        (radius_px, 0)
    };
    Mask::from_image(&line, cx, cy)
}

/// The black top-hat `closing(I) − I` with a `(2R+1)²` square element, by
/// separable line passes (see the module documentation).
///
/// ```
/// use image::{GrayImage, Luma};
/// use wellclear_vision::detect::black_top_hat;
/// let mut sky = GrayImage::from_pixel(32, 32, Luma([180]));
/// sky.put_pixel(10, 12, Luma([140])); // one dark pixel
/// let t = black_top_hat(&sky, 3);
/// assert_eq!(t.get_pixel(10, 12)[0], 40);
/// assert_eq!(t.get_pixel(20, 20)[0], 0);
/// ```
pub fn black_top_hat(image: &GrayImage, radius_px: u8) -> GrayImage {
    let (row, column) = (line_mask(radius_px, false), line_mask(radius_px, true));
    let dilated = grayscale_dilate(&grayscale_dilate(image, &row), &column);
    let mut closed = grayscale_erode(&grayscale_erode(&dilated, &row), &column);
    for (c, &i) in closed.iter_mut().zip(image.iter()) {
        *c = c.saturating_sub(i);
    }
    closed
}

/// σ-clipped mean and standard deviation of a 256-bin histogram.
fn clipped_statistics(histogram: &[u64; 256]) -> (f64, f64) {
    let (mut lo, mut hi) = (0.0, 255.0);
    let (mut mean, mut sigma) = (0.0, 0.0);
    for _ in 0..3 {
        let (mut n, mut s, mut s2) = (0.0, 0.0, 0.0);
        for (value, &count) in histogram.iter().enumerate() {
            let v = value as f64;
            if v >= lo && v <= hi {
                let c = count as f64;
                n += c;
                s += c * v;
                s2 += c * v * v;
            }
        }
        if n == 0.0 {
            break;
        }
        mean = s / n;
        sigma = (s2 / n - mean * mean).max(0.0).sqrt();
        lo = mean - 3.0 * sigma;
        hi = mean + 3.0 * sigma;
    }
    (mean, sigma)
}

/// Running moments of one blob.
#[derive(Clone, Copy)]
struct Blob {
    weight: f64,
    sum_u: f64,
    sum_v: f64,
    /// The seed pixel's centre, (u, v) px: the second moments are summed
    /// about it (exact zeros for a single pixel, no cancellation of
    /// squared frame coordinates).
    origin: (f64, f64),
    /// `Σ w Δu`, `Σ w Δv`, `Σ w Δu²`, `Σ w Δv²`, `Σ w Δu Δv` about `origin`.
    sum_du: f64,
    sum_dv: f64,
    sum_uu: f64,
    sum_vv: f64,
    sum_uv: f64,
    /// Longest length along the four lines of the extension, px (0: not
    /// extended).
    extended_px: f64,
    area: u32,
    peak: u8,
    bbox: (u32, u32, u32, u32),
    /// Min and max of the pixel centres projected on the 8 directions.
    projections: [(f64, f64); 8],
}

impl Blob {
    fn new(origin: (f64, f64)) -> Self {
        Self {
            weight: 0.0,
            sum_u: 0.0,
            sum_v: 0.0,
            origin,
            sum_du: 0.0,
            sum_dv: 0.0,
            sum_uu: 0.0,
            sum_vv: 0.0,
            sum_uv: 0.0,
            extended_px: 0.0,
            area: 0,
            peak: 0,
            bbox: (u32::MAX, u32::MAX, 0, 0),
            projections: [(f64::INFINITY, f64::NEG_INFINITY); 8],
        }
    }

    /// Adds the pixel `(x, y)` of top-hat response `t` to the moments, the
    /// area, peak and box, and the projections on `dirs`.
    fn add(&mut self, x: u32, y: u32, t: u8, dirs: &[(f64, f64); 8]) {
        let (u, v) = (f64::from(x) + 0.5, f64::from(y) + 0.5);
        let w = f64::from(t);
        self.weight += w;
        self.sum_u += w * u;
        self.sum_v += w * v;
        let (du, dv) = (u - self.origin.0, v - self.origin.1);
        self.sum_du += w * du;
        self.sum_dv += w * dv;
        self.sum_uu += w * du * du;
        self.sum_vv += w * dv * dv;
        self.sum_uv += w * du * dv;
        self.area += 1;
        self.peak = self.peak.max(t);
        self.bbox = (
            self.bbox.0.min(x),
            self.bbox.1.min(y),
            self.bbox.2.max(x),
            self.bbox.3.max(y),
        );
        for (p, &(c, s)) in self.projections.iter_mut().zip(dirs) {
            let q = u * c + v * s;
            *p = (p.0.min(q), p.1.max(q));
        }
    }

    /// The detection of this blob, its extent the larger of its Feret
    /// diameter over `dirs` and its extended length.
    fn detection(&self, dirs: &[(f64, f64); 8]) -> Detection {
        let feret_px = self
            .projections
            .iter()
            .zip(dirs)
            // A pixel's own width along the direction.
            .map(|(p, &(c, s))| p.1 - p.0 + c.abs() + s.abs())
            .fold(0.0, f64::max);
        Detection {
            centroid_px: self.centroid(),
            extent_px: feret_px.max(self.extended_px),
            area_px: self.area,
            peak_contrast: f64::from(self.peak),
            bbox_px: self.bbox,
        }
    }

    /// The centroid, (u, v) px.
    fn centroid(&self) -> (f64, f64) {
        (self.sum_u / self.weight, self.sum_v / self.weight)
    }

    /// The principal axes of the `T`-weighted second moments about the
    /// centroid, unit (major, minor); horizontal first for a blob without
    /// a preferred direction (a single pixel).
    fn principal_axes(&self) -> ((f64, f64), (f64, f64)) {
        let (du, dv) = (self.sum_du / self.weight, self.sum_dv / self.weight);
        let uu = self.sum_uu / self.weight - du * du;
        let vv = self.sum_vv / self.weight - dv * dv;
        let uv = self.sum_uv / self.weight - du * dv;
        let angle = 0.5 * (2.0 * uv).atan2(uu - vv);
        let (s, c) = angle.sin_cos();
        ((c, s), (-s, c))
    }
}

/// What the extension of a blob along its axes needs of the frame.
struct Extension<'a> {
    top_hat: &'a GrayImage,
    /// The filtered image's mean, grey levels.
    mean_grey: f64,
    /// A band column extends the blob when its sum of `T − μ` exceeds this,
    /// grey levels.
    threshold_grey: f64,
}

impl Extension<'_> {
    /// `Σ (T − μ)` over the 3 pixels across `axis` at `s` px along it from
    /// `centre` (nearest pixels; those outside the frame add nothing);
    /// `None` when the band's middle is outside the frame.
    fn band_sum(&self, centre: (f64, f64), axis: (f64, f64), s: f64) -> Option<f64> {
        let (width, height) = self.top_hat.dimensions();
        let pixel = |u: f64, v: f64| {
            let inside = u >= 0.0 && v >= 0.0 && u < f64::from(width) && v < f64::from(height);
            // In the frame, so the casts are in range.
            inside
                .then(|| f64::from(self.top_hat.get_pixel(u as u32, v as u32)[0]) - self.mean_grey)
        };
        let (u, v) = (centre.0 + s * axis.0, centre.1 + s * axis.1);
        let middle = pixel(u, v)?;
        let side = |n: f64| pixel(u - n * axis.1, v + n * axis.0).unwrap_or(0.0);
        Some(middle + side(-1.0) + side(1.0))
    }

    /// The longest length of `blob` (made of `pixels`) along its principal
    /// axes and the image's row and column through its centroid, px.
    fn longest_length(&self, pixels: &[(u32, u32)], blob: &Blob) -> f64 {
        let centre = blob.centroid();
        let (major, minor) = blob.principal_axes();
        [major, minor, (1.0, 0.0), (0.0, 1.0)]
            .into_iter()
            .map(|axis| self.length(pixels, centre, axis))
            .fold(0.0, f64::max)
    }

    /// The length of `pixels` along `axis` (through `centre`) once each end
    /// has stepped outwards over the band columns above the threshold, px:
    /// the span of the pixel centres plus a pixel's width along `axis`.
    fn length(&self, pixels: &[(u32, u32)], centre: (f64, f64), axis: (f64, f64)) -> f64 {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &(x, y) in pixels {
            let s =
                (f64::from(x) + 0.5 - centre.0) * axis.0 + (f64::from(y) + 0.5 - centre.1) * axis.1;
            lo = lo.min(s);
            hi = hi.max(s);
        }
        if lo > hi {
            return 0.0;
        }
        let above = |s: f64| {
            self.band_sum(centre, axis, s)
                .is_some_and(|b| b > self.threshold_grey)
        };
        for _ in 0..MAX_EXTENSION_PX {
            if !above(hi + 1.0) {
                break;
            }
            hi += 1.0;
        }
        for _ in 0..MAX_EXTENSION_PX {
            if !above(lo - 1.0) {
                break;
            }
            lo -= 1.0;
        }
        hi - lo + axis.0.abs() + axis.1.abs()
    }
}

/// The 8 directions of the Feret diameter, (cos, sin), every 22.5°.
fn directions() -> [(f64, f64); 8] {
    let mut d = [(0.0, 0.0); 8];
    for (k, slot) in d.iter_mut().enumerate() {
        let a = k as f64 * std::f64::consts::PI / 8.0;
        *slot = (a.cos(), a.sin());
    }
    d
}

/// Finds small dark targets in `image` (see the module documentation),
/// strongest first, with the frame's threshold statistics.
pub fn detect_with_statistics(
    image: &GrayImage,
    options: &DetectorOptions,
) -> Result<(Vec<Detection>, FrameStatistics), VisionError> {
    options.validate()?;
    let top_hat = black_top_hat(image, options.structuring_radius_px);
    let statistics = frame_statistics(&top_hat, options);
    let seed = statistics.seed_threshold_grey;
    // `threshold` keeps values strictly above its level: a pixel grows a
    // blob when T > ceil(grow) − 1, i.e. T ≥ grow.
    let grow_level = statistics.grow_threshold_grey.ceil().clamp(1.0, 255.0) as u8 - 1;
    let dirs = directions();
    let extension = options.extension_k.map(|k| Extension {
        top_hat: &top_hat,
        mean_grey: statistics.mean_grey,
        threshold_grey: k * 3f64.sqrt() * statistics.sigma_grey,
    });
    let mut claimed: HashSet<(u32, u32)> = HashSet::new();
    let mut blobs: Vec<Blob> = Vec::new();
    for &(_, sx, sy) in &strongest_seeds(&top_hat, seed) {
        if blobs.len() >= options.max_detections {
            break;
        }
        if claimed.contains(&(sx, sy)) {
            continue;
        }
        let pixels = seed_blob_pixels(&top_hat, grow_level, (sx, sy));
        let mut blob = Blob::new((f64::from(sx) + 0.5, f64::from(sy) + 0.5));
        for &(x, y) in &pixels {
            claimed.insert((x, y));
            blob.add(x, y, top_hat.get_pixel(x, y)[0], &dirs);
        }
        if let Some(extension) = &extension
            && blob.weight > 0.0
        {
            blob.extended_px = extension.longest_length(&pixels, &blob);
        }
        blobs.push(blob);
    }
    let mut detections: Vec<Detection> = blobs
        .iter()
        .filter(|b| b.area > 0 && f64::from(b.peak) >= seed && b.weight > 0.0)
        .map(|b| b.detection(&dirs))
        .collect();
    detections.sort_by(|a, b| b.peak_contrast.total_cmp(&a.peak_contrast));
    detections.truncate(options.max_detections);
    Ok((detections, statistics))
}

/// The threshold stage of one frame: the σ-clipped statistics of its
/// top-hat image and the seed and growth thresholds they set.
fn frame_statistics(top_hat: &GrayImage, options: &DetectorOptions) -> FrameStatistics {
    let mut histogram = [0u64; 256];
    for &t in top_hat.iter() {
        if let Some(h) = histogram.get_mut(usize::from(t)) {
            *h += 1;
        }
    }
    let (mean, sigma) = clipped_statistics(&histogram);
    let seed = mean + (options.threshold_k * sigma).max(options.min_threshold_grey);
    let grow = mean + (options.hysteresis_k * sigma).max(options.min_threshold_grey);
    FrameStatistics {
        mean_grey: mean,
        sigma_grey: sigma,
        seed_threshold_grey: seed,
        grow_threshold_grey: grow,
    }
}

/// The seeds (pixels of `top_hat` at or above `seed`), strongest first,
/// ties in reading order. Labelling only windows around them (instead of
/// the whole frame, whose hysteresis mask holds hundreds of noise pixels)
/// keeps a frame's cost at the top-hat's.
fn strongest_seeds(top_hat: &GrayImage, seed: f64) -> Vec<(u8, u32, u32)> {
    let mut seeds: Vec<(u8, u32, u32)> = top_hat
        .enumerate_pixels()
        .filter(|(_, _, t)| f64::from(t[0]) >= seed)
        .map(|(x, y, t)| (t[0], x, y))
        .collect();
    seeds.sort_by(|a, b| b.0.cmp(&a.0).then((a.2, a.1).cmp(&(b.2, b.1))));
    seeds
}

/// The pixels of the blob grown from the seed `(sx, sy)`: 8-connected,
/// above `grow_level`, labelled in a window about the seed that doubles
/// while the blob touches an edge of it inside the frame.
fn seed_blob_pixels(top_hat: &GrayImage, grow_level: u8, (sx, sy): (u32, u32)) -> Vec<(u32, u32)> {
    let (width, height) = top_hat.dimensions();
    let mut half = INITIAL_WINDOW_HALF_PX;
    loop {
        let (x0, y0) = (sx.saturating_sub(half), sy.saturating_sub(half));
        let (x1, y1) = ((sx + half).min(width - 1), (sy + half).min(height - 1));
        let window = crop_imm(top_hat, x0, y0, x1 - x0 + 1, y1 - y0 + 1).to_image();
        let mask = threshold(&window, grow_level, ThresholdType::Binary);
        let labels = connected_components(&mask, Connectivity::Eight, Luma([0u8]));
        let seed_label = labels.get_pixel(sx - x0, sy - y0)[0];
        let pixels: Vec<(u32, u32)> = labels
            .enumerate_pixels()
            .filter(|(_, _, l)| l[0] == seed_label)
            .map(|(x, y, _)| (x + x0, y + y0))
            .collect();
        // A blob touching a window edge that is not the frame's may
        // continue beyond it: label a larger window.
        let clipped = pixels.iter().any(|&(x, y)| {
            (x == x0 && x0 > 0)
                || (y == y0 && y0 > 0)
                || (x == x1 && x1 < width - 1)
                || (y == y1 && y1 < height - 1)
        });
        let whole = x0 == 0 && y0 == 0 && x1 == width - 1 && y1 == height - 1;
        if !clipped || whole {
            return pixels;
        }
        half = half.saturating_mul(2);
    }
}

/// Finds small dark targets in `image`, strongest first (see the module
/// documentation).
///
/// ```
/// use image::{GrayImage, Luma};
/// use wellclear_vision::{detect, DetectorOptions};
/// let mut sky = GrayImage::from_pixel(64, 48, Luma([180]));
/// for (x, y) in [(20, 30), (21, 30), (22, 30)] {
///     sky.put_pixel(x, y, Luma([150]));
/// }
/// let found = detect(&sky, &DetectorOptions::default()).unwrap();
/// assert_eq!(found.len(), 1);
/// assert_eq!(found[0].centroid_px, (21.5, 30.5));
/// assert_eq!(found[0].area_px, 3);
/// ```
pub fn detect(image: &GrayImage, options: &DetectorOptions) -> Result<Vec<Detection>, VisionError> {
    detect_with_statistics(image, options).map(|(d, _)| d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    fn noisy_sky(seed: u64, sigma: f64) -> GrayImage {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let normal = Normal::new(0.0, sigma).unwrap();
        GrayImage::from_fn(320, 240, |_, y| {
            let b = 160.0 + 0.1 * f64::from(y) + normal.sample(&mut rng);
            Luma([b.round().clamp(0.0, 255.0) as u8])
        })
    }

    /// The top-hat against a brute-force closing with the full square.
    #[test]
    fn separable_top_hat_equals_the_square_closing() {
        let image = noisy_sky(1, 10.0);
        let fast = black_top_hat(&image, 3);
        let square = Mask::square(3);
        let closed = grayscale_erode(&grayscale_dilate(&image, &square), &square);
        for (x, y, p) in fast.enumerate_pixels() {
            let expected = closed.get_pixel(x, y)[0] - image.get_pixel(x, y)[0];
            assert_eq!(p[0], expected, "({x}, {y})");
        }
    }

    #[test]
    fn smooth_backgrounds_give_no_response() {
        // A ramp and a broad dark bowl (a 60 px wide cloud gap) pass
        // through the closing unchanged.
        let image = GrayImage::from_fn(200, 100, |x, y| {
            let dx = f64::from(x) - 100.0;
            let dy = f64::from(y) - 50.0;
            Luma([(150.0
                + 0.2 * f64::from(y)
                + 20.0 * (1.0 - (-(dx * dx + dy * dy) / 1800.0).exp())) as u8])
        });
        let t = black_top_hat(&image, 3);
        assert!(t.iter().all(|&v| v <= 1), "max {:?}", t.iter().max());
        assert!(
            detect(&image, &DetectorOptions::default())
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn noise_alone_gives_few_detections_and_a_target_is_found() {
        let mut false_alarms = 0;
        for seed in 0..10 {
            let image = noisy_sky(seed, 3.0);
            let (found, stats) =
                detect_with_statistics(&image, &DetectorOptions::default()).unwrap();
            false_alarms += found.len();
            // The filtered noise floor: σ of the order of the sensor's.
            assert!((1.5..4.5).contains(&stats.sigma_grey), "{stats:?}");
        }
        // 10 frames of 77k pixels.
        assert!(false_alarms <= 2, "{false_alarms}");
        let mut image = noisy_sky(99, 3.0);
        for (x, y, d) in [(100, 80, 30), (101, 80, 20), (100, 81, 10)] {
            let p = image.get_pixel_mut(x, y);
            p[0] = p[0].saturating_sub(d);
        }
        // The target is the strongest blob (a noise blob may join it).
        let found = detect(&image, &DetectorOptions::default()).unwrap();
        assert!(!found.is_empty() && found.len() <= 2, "{found:?}");
        let c = found[0].centroid_px;
        assert!(
            (c.0 - 100.9).abs() < 0.5 && (c.1 - 80.7).abs() < 0.5,
            "{c:?}"
        );
    }

    #[test]
    fn extent_and_centroid_of_a_bar() {
        // A 10 × 2 px dark bar: Feret diameter √(10² + 2²).
        let mut image = GrayImage::from_pixel(64, 64, Luma([200]));
        for x in 20..30 {
            for y in 40..42 {
                image.put_pixel(x, y, Luma([150]));
            }
        }
        let found = detect(&image, &DetectorOptions::default()).unwrap();
        assert_eq!(found.len(), 1);
        let d = found[0];
        assert_relative_eq!(d.centroid_px.0, 25.0, epsilon = 1e-9);
        assert_relative_eq!(d.centroid_px.1, 41.0, epsilon = 1e-9);
        assert_eq!(d.area_px, 20);
        assert_eq!(d.bbox_px, (20, 40, 29, 41));
        assert_eq!(d.peak_contrast, 50.0);
        assert!(
            (10.0..=104f64.sqrt() + 1e-9).contains(&d.extent_px),
            "{}",
            d.extent_px
        );
    }

    /// A part too faint to join the blob (4 grey levels, under the 6 grey
    /// floor of the thresholds) still counts in the extent: without noise
    /// the walk follows it exactly.
    #[test]
    fn faint_thin_parts_extend_the_extent() {
        let mut image = GrayImage::from_pixel(64, 48, Luma([200]));
        for x in 22..40 {
            image.put_pixel(x, 20, Luma([196]));
        }
        for (x, y) in [(30, 20), (31, 20), (30, 21), (31, 21)] {
            image.put_pixel(x, y, Luma([160]));
        }
        let found = detect(&image, &DetectorOptions::default()).unwrap();
        assert_eq!(found.len(), 1, "{found:?}");
        let d = found[0];
        assert_eq!((d.area_px, d.bbox_px), (4, (30, 20, 31, 21)));
        assert_relative_eq!(d.extent_px, 18.0, epsilon = 1e-9);
        let blob_only = DetectorOptions {
            extension_k: None,
            ..DetectorOptions::default()
        };
        // Without the extension: the core's diagonal, √8.
        let d = detect(&image, &blob_only).unwrap()[0];
        assert_relative_eq!(d.extent_px, 8f64.sqrt(), epsilon = 1e-9);
    }

    /// In σ = 3 noise (40 frames): a 22 px line straddling two rows (8
    /// grey levels in each, mostly under the growth threshold μ + 3.5 s ≈
    /// 15; band sum 16 ≈ 2.9 σ_B, so 2.5 % of its columns fall under the
    /// threshold and stop a walk early) is measured 19.6 px long on
    /// average, where the blob alone is 3.6 px; a one-pixel target's
    /// extent is 2.35 px on average instead of its √2 (the longest of the
    /// walks, each overrunning by about 0.24 px per end).
    #[test]
    fn the_extension_in_noise() {
        let blob_only = DetectorOptions {
            extension_k: None,
            ..DetectorOptions::default()
        };
        let (mut extended, mut alone, mut single) = (0.0, 0.0, 0.0);
        const SEEDS: u64 = 40;
        for seed in 0..SEEDS {
            let mut image = noisy_sky(100 + seed, 3.0);
            for x in 140..162 {
                for y in [100, 101] {
                    let p = image.get_pixel_mut(x, y);
                    p[0] = p[0].saturating_sub(8);
                }
            }
            for (x, y) in [(150, 100), (151, 100), (150, 101), (151, 101)] {
                let p = image.get_pixel_mut(x, y);
                p[0] = p[0].saturating_sub(32);
            }
            let strongest = |options: &DetectorOptions| {
                detect(&image, options)
                    .unwrap()
                    .into_iter()
                    .find(|d| (d.centroid_px.0 - 151.0).abs() < 4.0)
                    .unwrap()
            };
            extended += strongest(&DetectorOptions::default()).extent_px;
            alone += strongest(&blob_only).extent_px;
            let mut image = noisy_sky(200 + seed, 3.0);
            let p = image.get_pixel_mut(60, 60);
            p[0] = p[0].saturating_sub(40);
            let d = detect(&image, &DetectorOptions::default())
                .unwrap()
                .into_iter()
                .find(|d| d.bbox_px.0.abs_diff(60) <= 1 && d.bbox_px.1.abs_diff(60) <= 1)
                .unwrap();
            single += d.extent_px;
        }
        let n = SEEDS as f64;
        let (extended, alone, single) = (extended / n, alone / n, single / n);
        // Measured: 19.6, 3.6 and 2.35 px.
        assert!((extended - 22.0).abs() < 3.0, "{extended} px");
        assert!(alone < 8.0, "{alone} px");
        assert!(single < 3.0, "{single} px");
    }

    #[test]
    fn detections_are_strongest_first_and_capped() {
        let mut image = GrayImage::from_pixel(128, 64, Luma([200]));
        for k in 0..6u32 {
            image.put_pixel(10 + 20 * k, 30, Luma([(190 - 20 * k) as u8]));
        }
        let options = DetectorOptions {
            max_detections: 4,
            ..DetectorOptions::default()
        };
        let found = detect(&image, &options).unwrap();
        assert_eq!(found.len(), 4);
        assert!(
            found
                .windows(2)
                .all(|w| w[0].peak_contrast >= w[1].peak_contrast)
        );
        assert_eq!(found[0].peak_contrast, 110.0);
    }

    #[test]
    fn bad_options_are_refused() {
        let image = GrayImage::new(32, 32);
        let bad = DetectorOptions {
            hysteresis_k: 7.0,
            ..DetectorOptions::default()
        };
        assert!(matches!(
            detect(&image, &bad),
            Err(VisionError::Invalid {
                field: "hysteresis_k",
                ..
            })
        ));
        let bad = DetectorOptions {
            structuring_radius_px: 0,
            ..DetectorOptions::default()
        };
        assert!(detect(&image, &bad).is_err());
    }
}
