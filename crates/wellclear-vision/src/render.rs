//! Frame rendering: sky, clouds, sensor noise and the intruders' silhouettes.
//!
//! The model, per pixel (grey levels, 0–255):
//!
//! `I = clamp(round(B(u, v) − C(r) · a(u, v) + σ_n · z))`
//!
//! * `B` is the background, built once per run ([`Sky::new`]): a vertical
//!   gradient from [`SceneOptions::sky_top_grey`] to
//!   [`SceneOptions::sky_bottom_grey`] (the sky brightens towards the
//!   horizon) plus clouds: three octaves of smooth value noise (lattice
//!   [`SceneOptions::cloud_scale_px`], /2, /4) shaped by a smoothstep into
//!   patches covering about [`SceneOptions::cloud_cover`] of the frame, up
//!   to [`SceneOptions::cloud_amplitude_grey`] brighter. The clouds are fixed
//!   in the image (far away, and a straight-flying ownship barely sweeps
//!   them); their features are tens of pixels wide, which the detector's
//!   7 px structuring element is meant to reject.
//! * `a` is the fraction of the pixel's area the target covers (0–1),
//!   by supersampling on a regular grid (16², 8² or 4² points per pixel for
//!   small, medium and large targets), only within the target's bounding
//!   box: a target of a tenth of a pixel dims one pixel by a tenth of its
//!   contrast, so the detection range follows from geometry and noise, not
//!   from a threshold on size.
//! * `C(r) = C₀ exp(−3.912 r / V)` is the target's contrast (it is darker
//!   than the sky by [`SceneOptions::target_contrast_grey`] at zero range),
//!   attenuated by haze with Koschmieder's law for the meteorological
//!   visibility `V` ([`SceneOptions::visibility_m`]).
//! * `z` is a standard normal draw per pixel and frame, σ_n =
//!   [`SceneOptions::noise_sigma_grey`]: one of 2¹⁶ equiprobable normal
//!   quantiles picked by 16 random bits, a few times cheaper than a
//!   ziggurat draw and exact to ±4.2 σ (beyond, real sensors are ruled by
//!   hot pixels and other non-Gaussian defects this model leaves out).
//!
//! The target is a box model of a light aircraft scaled by its wingspan `b`
//! (proportions of a Cessna 172: 11 m span, 8.3 m long): a fuselage
//! 0.8 b × 0.12 b × 0.12 b, a wing b × 0.14 b × 0.02 b, a horizontal tail
//! 0.34 b × 0.08 b and a fin 0.15 b high. Each box is projected corner by
//! corner through the pinhole camera and filled as the convex hull of its
//! corners (exact for a convex solid); the target's pose follows its
//! velocity (heading and flight-path angle, no roll; a hovering target
//! faces north). Seen head-on a 10 m aircraft shows about 3.5 m² (fuselage
//! and wing edge), from the side about 12 m², from above about 25 m².

use image::GrayImage;
use nalgebra::{Matrix3, Point3, Vector3};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use wellclear_core::OwnshipState;
use wellclear_sense::TargetTruth;

use crate::camera::{ImageCamera, heading_rad};
use crate::error::{VisionError, check_range};

/// Koschmieder's constant: the contrast falls to 2 % (the eye's threshold)
/// at the meteorological visibility, `ln 50 ≈ 3.912`.
const KOSCHMIEDER: f64 = 3.912;

/// What the sky and the sensor look like.
///
/// Defaults: a daylight sky from grey 165 at the top of the frame to 205 at
/// the bottom; clouds up to 20 grey levels brighter over about 40 % of the
/// frame, 120 px lattice; sensor noise σ = 3 grey levels (a good CMOS
/// sensor at daylight exposure: SNR ≈ 60 on a grey-180 sky); a target 40
/// grey levels darker than the sky (a painted aircraft against bright
/// haze, ~22 % contrast); 30 km visibility (a clear day).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneOptions {
    /// Sky brightness at the top row, grey levels.
    pub sky_top_grey: f64,
    /// Sky brightness at the bottom row, grey levels.
    pub sky_bottom_grey: f64,
    /// Largest brightening by a cloud, grey levels (0: no clouds).
    pub cloud_amplitude_grey: f64,
    /// Fraction of the frame under cloud, about (0–1).
    pub cloud_cover: f64,
    /// Lattice spacing of the coarsest cloud octave, px.
    pub cloud_scale_px: f64,
    /// Standard deviation of the per-pixel sensor noise, grey levels.
    pub noise_sigma_grey: f64,
    /// How much darker than the sky the target is at zero range, grey levels.
    pub target_contrast_grey: f64,
    /// Meteorological visibility for the haze attenuation of the contrast, m
    /// (`f64::INFINITY`: none).
    pub visibility_m: f64,
}

impl Default for SceneOptions {
    fn default() -> Self {
        Self {
            sky_top_grey: 165.0,
            sky_bottom_grey: 205.0,
            cloud_amplitude_grey: 20.0,
            cloud_cover: 0.4,
            cloud_scale_px: 120.0,
            noise_sigma_grey: 3.0,
            target_contrast_grey: 40.0,
            visibility_m: 30_000.0,
        }
    }
}

impl SceneOptions {
    /// Checks every field against its domain.
    pub fn validate(&self) -> Result<(), VisionError> {
        check_range("sky_top_grey", self.sky_top_grey, 0.0, 255.0)?;
        check_range("sky_bottom_grey", self.sky_bottom_grey, 0.0, 255.0)?;
        check_range(
            "cloud_amplitude_grey",
            self.cloud_amplitude_grey,
            0.0,
            255.0,
        )?;
        check_range("cloud_cover", self.cloud_cover, 0.0, 1.0)?;
        check_range("cloud_scale_px", self.cloud_scale_px, 4.0, 1e5)?;
        check_range("noise_sigma_grey", self.noise_sigma_grey, 0.0, 100.0)?;
        check_range(
            "target_contrast_grey",
            self.target_contrast_grey,
            -255.0,
            255.0,
        )?;
        if !(self.visibility_m > 0.0) {
            return Err(crate::error::invalid(
                "visibility_m",
                format!("{}: must be positive (or infinite)", self.visibility_m),
            ));
        }
        Ok(())
    }

    /// The target's contrast at range `range_m`, grey levels (haze-attenuated).
    ///
    /// ```
    /// use wellclear_vision::SceneOptions;
    /// let scene = SceneOptions::default();
    /// assert_eq!(scene.contrast_grey(0.0), 40.0);
    /// assert!((scene.contrast_grey(2000.0) - 30.9).abs() < 0.1); // e^(−3.912·2/30)
    /// ```
    pub fn contrast_grey(&self, range_m: f64) -> f64 {
        self.target_contrast_grey * (-KOSCHMIEDER * range_m / self.visibility_m).exp()
    }
}

/// The noise-free background of a run (gradient and clouds), built once.
#[derive(Clone, Debug, PartialEq)]
pub struct Sky {
    width_px: u32,
    height_px: u32,
    scene: SceneOptions,
    /// Row-major background, grey levels.
    background: Vec<f32>,
    /// `σ_n Φ⁻¹((i + ½) / 2¹⁶)`: the sensor noise as 2¹⁶ equiprobable
    /// quantiles, indexed by 16 random bits per pixel.
    noise_table: Vec<f32>,
}

/// Entries of the noise quantile table (16 random bits per pixel).
const NOISE_TABLE_LEN: usize = 1 << 16;

/// `3t² − 2t³` on `[0, 1]`: value-noise interpolation without kinks at the
/// lattice lines (a kink would be a thin ridge to the top-hat).
fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// One octave of value noise on a lattice of `scale_px`.
struct ValueNoise {
    columns: usize,
    values: Vec<f64>,
    scale_px: f64,
}

impl ValueNoise {
    fn new(width_px: u32, height_px: u32, scale_px: f64, rng: &mut ChaCha8Rng) -> Self {
        // Lattice sizes are small (a frame over a few pixels); the casts
        // cannot truncate a meaningful value.
        let columns = (f64::from(width_px) / scale_px).ceil() as usize + 2;
        let rows = (f64::from(height_px) / scale_px).ceil() as usize + 2;
        let values = (0..columns * rows).map(|_| rng.random::<f64>()).collect();
        Self {
            columns,
            values,
            scale_px,
        }
    }

    fn at(&self, x: f64, y: f64) -> f64 {
        let (gx, gy) = (x / self.scale_px, y / self.scale_px);
        let (i, j) = (gx.floor() as usize, gy.floor() as usize);
        let (tx, ty) = (smoothstep(gx - gx.floor()), smoothstep(gy - gy.floor()));
        let v = |i: usize, j: usize| {
            self.values
                .get(j * self.columns + i)
                .copied()
                .unwrap_or(0.5)
        };
        let top = v(i, j) + (v(i + 1, j) - v(i, j)) * tx;
        let bottom = v(i, j + 1) + (v(i + 1, j + 1) - v(i, j + 1)) * tx;
        top + (bottom - top) * ty
    }
}

impl Sky {
    /// The background for `camera` and `scene`, clouds drawn from `seed`.
    pub fn new(camera: &ImageCamera, scene: &SceneOptions, seed: u64) -> Result<Self, VisionError> {
        camera.validate()?;
        scene.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let octaves: Vec<(ValueNoise, f64)> = [(1.0, 1.0), (0.5, 0.5), (0.25, 0.25)]
            .into_iter()
            .map(|(scale, weight)| {
                (
                    ValueNoise::new(
                        camera.width_px,
                        camera.height_px,
                        scene.cloud_scale_px * scale,
                        &mut rng,
                    ),
                    weight,
                )
            })
            .collect();
        let total_weight: f64 = octaves.iter().map(|(_, w)| w).sum();
        // The octave sum is ~N(0.5, 0.13²)-like; map its upper tail to cloud
        // density so about `cloud_cover` of the frame is cloudy, with soft
        // edges 0.1 wide in noise units (~10–20 px in the image).
        let edge = 0.5 + 0.13 * normal_quantile(1.0 - scene.cloud_cover.clamp(0.001, 0.999));
        let (w, h) = (camera.width_px as usize, camera.height_px as usize);
        let mut background = Vec::with_capacity(w * h);
        for y in 0..h {
            let yc = y as f64 + 0.5;
            let gradient = scene.sky_top_grey
                + (scene.sky_bottom_grey - scene.sky_top_grey) * yc / camera.height_px as f64;
            for x in 0..w {
                let xc = x as f64 + 0.5;
                let density = if scene.cloud_amplitude_grey > 0.0 {
                    let n =
                        octaves.iter().map(|(o, wt)| o.at(xc, yc) * wt).sum::<f64>() / total_weight;
                    smoothstep((n - edge) / 0.1 + 0.5)
                } else {
                    0.0
                };
                background.push((gradient + scene.cloud_amplitude_grey * density) as f32);
            }
        }
        let noise_table = (0..NOISE_TABLE_LEN)
            .map(|i| {
                (scene.noise_sigma_grey
                    * normal_quantile((i as f64 + 0.5) / NOISE_TABLE_LEN as f64))
                    as f32
            })
            .collect();
        Ok(Self {
            width_px: camera.width_px,
            height_px: camera.height_px,
            scene: *scene,
            background,
            noise_table,
        })
    }

    /// Its scene settings.
    pub fn scene(&self) -> &SceneOptions {
        &self.scene
    }

    /// Its size, (width, height) px.
    pub fn size_px(&self) -> (u32, u32) {
        (self.width_px, self.height_px)
    }

    /// The noise-free background at pixel `(x, y)`, grey levels.
    pub fn background_grey(&self, x: u32, y: u32) -> Option<f64> {
        if x >= self.width_px || y >= self.height_px {
            return None;
        }
        self.background
            .get(y as usize * self.width_px as usize + x as usize)
            .map(|&b| f64::from(b))
    }

    /// The noise-free background as an image (rounded).
    pub fn to_image(&self) -> GrayImage {
        GrayImage::from_fn(self.width_px, self.height_px, |x, y| {
            image::Luma([self
                .background_grey(x, y)
                .unwrap_or(0.0)
                .round()
                .clamp(0.0, 255.0) as u8])
        })
    }
}

/// Acklam's rational approximation of the standard normal quantile
/// (relative error < 1.2e-9), for `p` in (0, 1).
fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// One box of the aircraft model, body frame (x forward, y right, z down),
/// in wingspans: centre and half sizes.
struct BodyBox {
    centre: [f64; 3],
    half: [f64; 3],
}

/// The box model (see the module documentation).
const AIRCRAFT: [BodyBox; 4] = [
    // Fuselage.
    BodyBox {
        centre: [0.0, 0.0, 0.0],
        half: [0.40, 0.06, 0.06],
    },
    // Wing, mid-fuselage, slightly forward.
    BodyBox {
        centre: [0.05, 0.0, 0.0],
        half: [0.07, 0.50, 0.01],
    },
    // Horizontal tail.
    BodyBox {
        centre: [-0.36, 0.0, 0.0],
        half: [0.04, 0.17, 0.0075],
    },
    // Fin, above the tail cone.
    BodyBox {
        centre: [-0.35, 0.0, -0.135],
        half: [0.05, 0.0075, 0.075],
    },
];

/// The body-to-NED rotation of a target flying along `velocity_ned_mps`:
/// columns forward, right wing, down; no roll.
fn body_axes(velocity_ned_mps: &Vector3<f64>) -> Matrix3<f64> {
    let horizontal = velocity_ned_mps.x.hypot(velocity_ned_mps.y);
    let heading = if horizontal > 1e-9 {
        velocity_ned_mps.y.atan2(velocity_ned_mps.x)
    } else {
        0.0
    };
    let gamma = if velocity_ned_mps.norm() > 1e-9 {
        (-velocity_ned_mps.z).atan2(horizontal)
    } else {
        0.0
    };
    let (sh, ch) = heading.sin_cos();
    let (sg, cg) = gamma.sin_cos();
    let forward = Vector3::new(cg * ch, cg * sh, -sg);
    let right = Vector3::new(-sh, ch, 0.0);
    let down = forward.cross(&right);
    Matrix3::from_columns(&[forward, right, down])
}

/// A convex polygon in pixel coordinates as half-planes `a u + b v + c ≥ 0`,
/// with its bounding box.
struct ConvexPolygon {
    edges: Vec<[f64; 3]>,
    min: (f64, f64),
    max: (f64, f64),
}

impl ConvexPolygon {
    /// The convex hull of `points` (Andrew's monotone chain); `None` if it
    /// has no area.
    fn hull(mut points: Vec<(f64, f64)>) -> Option<Self> {
        points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
            (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
        };
        let mut hull: Vec<(f64, f64)> = Vec::with_capacity(2 * points.len());
        for pass in 0..2 {
            let start = hull.len();
            let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
                Box::new(points.iter())
            } else {
                Box::new(points.iter().rev())
            };
            for &p in iter {
                while hull.len() >= start + 2
                    && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
                {
                    hull.pop();
                }
                hull.push(p);
            }
            hull.pop();
        }
        if hull.len() < 3 {
            return None;
        }
        let mut edges = Vec::with_capacity(hull.len());
        let (mut min, mut max) = (
            (f64::INFINITY, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for (k, &p) in hull.iter().enumerate() {
            let q = hull[(k + 1) % hull.len()];
            // Counter-clockwise (in u-right, v-down axes: the cross product
            // sign convention above) ⇒ the inside is to the left of p→q.
            edges.push([
                -(q.1 - p.1),
                q.0 - p.0,
                (q.1 - p.1) * p.0 - (q.0 - p.0) * p.1,
            ]);
            min = (min.0.min(p.0), min.1.min(p.1));
            max = (max.0.max(p.0), max.1.max(p.1));
        }
        Some(Self { edges, min, max })
    }

    fn contains(&self, u: f64, v: f64) -> bool {
        self.edges.iter().all(|e| e[0] * u + e[1] * v + e[2] >= 0.0)
    }

    fn overlaps(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> bool {
        self.max.0 >= x0 && self.min.0 <= x1 && self.max.1 >= y0 && self.min.1 <= y1
    }
}

/// The silhouette of one target: its convex parts, in pixels.
fn silhouette(
    camera: &ImageCamera,
    heading: f64,
    own: &OwnshipState,
    target: &TargetTruth,
) -> Vec<ConvexPolygon> {
    let axes = body_axes(&target.velocity_ned_mps);
    let relative = target.position_ned_m - own.position_ned_m;
    let mut parts = Vec::with_capacity(AIRCRAFT.len());
    'boxes: for part in &AIRCRAFT {
        let mut corners = Vec::with_capacity(8);
        for k in 0..8 {
            let sign = |bit: usize| if k & bit == 0 { -1.0 } else { 1.0 };
            let body = Vector3::new(
                part.centre[0] + sign(1) * part.half[0],
                part.centre[1] + sign(2) * part.half[1],
                part.centre[2] + sign(4) * part.half[2],
            ) * target.wingspan_m;
            match camera.project(heading, &(relative + axes * body)) {
                Some((px, _)) => corners.push(px),
                // A box straddling the focal plane has no finite
                // silhouette; at that range the target fills the view and
                // its other parts still show.
                None => continue 'boxes,
            }
        }
        if let Some(polygon) = ConvexPolygon::hull(corners) {
            parts.push(polygon);
        }
    }
    parts
}

/// A target's area coverage over its bounding box.
struct Coverage {
    x0: u32,
    y0: u32,
    width: u32,
    height: u32,
    /// Row-major fractions, 0–1.
    fraction: Vec<f32>,
    contrast_grey: f32,
}

fn coverage(camera: &ImageCamera, parts: &[ConvexPolygon], contrast_grey: f64) -> Option<Coverage> {
    let (mut min, mut max) = (
        (f64::INFINITY, f64::INFINITY),
        (f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for p in parts {
        min = (min.0.min(p.min.0), min.1.min(p.min.1));
        max = (max.0.max(p.max.0), max.1.max(p.max.1));
    }
    let (w, h) = (f64::from(camera.width_px), f64::from(camera.height_px));
    if parts.is_empty() || max.0 < 0.0 || max.1 < 0.0 || min.0 >= w || min.1 >= h {
        return None;
    }
    // Clipped to the image, so the casts are in range.
    let x0 = min.0.floor().max(0.0) as u32;
    let y0 = min.1.floor().max(0.0) as u32;
    let x1 = (max.0.floor() as u32).min(camera.width_px - 1);
    let y1 = (max.1.floor() as u32).min(camera.height_px - 1);
    let (width, height) = (x1 - x0 + 1, y1 - y0 + 1);
    // Finer sampling for small targets, whose sub-pixel coverage decides
    // detection; large ones are many pixels wide and cost per sample.
    let area_px = u64::from(width) * u64::from(height);
    let n: u32 = if area_px <= 256 {
        16
    } else if area_px <= 16_384 {
        8
    } else {
        4
    };
    let step = 1.0 / f64::from(n);
    let mut fraction = Vec::with_capacity(area_px as usize);
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (px0, py0) = (f64::from(x), f64::from(y));
            let (px1, py1) = (px0 + 1.0, py0 + 1.0);
            let near: Vec<&ConvexPolygon> = parts
                .iter()
                .filter(|p| p.overlaps(px0, py0, px1, py1))
                .collect();
            if near.is_empty() {
                fraction.push(0.0);
                continue;
            }
            if near.iter().any(|p| {
                p.contains(px0, py0)
                    && p.contains(px1, py0)
                    && p.contains(px0, py1)
                    && p.contains(px1, py1)
            }) {
                fraction.push(1.0);
                continue;
            }
            let mut inside = 0u32;
            for j in 0..n {
                let v = py0 + (f64::from(j) + 0.5) * step;
                for i in 0..n {
                    let u = px0 + (f64::from(i) + 0.5) * step;
                    if near.iter().any(|p| p.contains(u, v)) {
                        inside += 1;
                    }
                }
            }
            fraction.push(inside as f32 / (n * n) as f32);
        }
    }
    Some(Coverage {
        x0,
        y0,
        width,
        height,
        fraction,
        contrast_grey: contrast_grey as f32,
    })
}

/// The pixel position of a target's reference point (its `position_ned_m`)
/// and its range, m; `None` behind the camera.
pub fn truth_pixel(
    camera: &ImageCamera,
    own: &OwnshipState,
    target: &TargetTruth,
) -> Option<((f64, f64), f64)> {
    let relative = target.position_ned_m - own.position_ned_m;
    camera
        .project(heading_rad(own), &relative)
        .map(|(px, _)| (px, relative.norm()))
}

/// Renders one frame: the sky, fresh sensor noise from `rng`, and every
/// target in front of the camera (see the module documentation).
///
/// Only the targets' bounding boxes are rasterised; the rest of the frame
/// costs 16 random bits, a table look-up and an addition per pixel.
pub fn render_frame(
    camera: &ImageCamera,
    sky: &Sky,
    own: &OwnshipState,
    targets: &[TargetTruth],
    rng: &mut ChaCha8Rng,
) -> Result<GrayImage, VisionError> {
    if sky.size_px() != (camera.width_px, camera.height_px) {
        return Err(VisionError::SizeMismatch {
            expected_px: (camera.width_px, camera.height_px),
            actual_px: sky.size_px(),
        });
    }
    let heading = heading_rad(own);
    let scene = &sky.scene;
    let coverages: Vec<Coverage> = targets
        .iter()
        .filter(|t| t.wingspan_m.is_finite() && t.wingspan_m > 0.0)
        .filter_map(|t| {
            let range_m = (t.position_ned_m - own.position_ned_m).norm();
            let parts = silhouette(camera, heading, own, t);
            coverage(camera, &parts, scene.contrast_grey(range_m))
        })
        .collect();
    let (w, h) = (camera.width_px as usize, camera.height_px as usize);
    let mut frame = GrayImage::new(camera.width_px, camera.height_px);
    let mut row = vec![0f32; w];
    let mut bits = vec![0u8; 2 * w];
    for (y, (out, bg)) in frame
        .chunks_exact_mut(w)
        .zip(sky.background.chunks_exact(w))
        .enumerate()
        .take(h)
    {
        rng.fill_bytes(&mut bits);
        for ((r, &b), pair) in row.iter_mut().zip(bg).zip(bits.chunks_exact(2)) {
            let index = usize::from(u16::from_le_bytes([pair[0], pair[1]]));
            *r = b + sky.noise_table.get(index).copied().unwrap_or(0.0);
        }
        for c in &coverages {
            let y = y as u32;
            if y < c.y0 || y >= c.y0 + c.height {
                continue;
            }
            let start = ((y - c.y0) * c.width) as usize;
            let cov = c
                .fraction
                .get(start..start + c.width as usize)
                .unwrap_or(&[]);
            let x0 = c.x0 as usize;
            for (r, &a) in row.iter_mut().skip(x0).zip(cov) {
                *r -= c.contrast_grey * a;
            }
        }
        // Round half up by truncation after the clamp (values are ≥ 0):
        // `f32::round` is a library call per pixel, this vectorises.
        for (o, &r) in out.iter_mut().zip(&row) {
            *o = (r.clamp(0.0, 255.0) + 0.5) as u8;
        }
    }
    Ok(frame)
}

/// The projected silhouette's largest extent of a target, px, if in front
/// (the distance between the extreme corners of its parts' hulls).
pub fn projected_extent_px(
    camera: &ImageCamera,
    own: &OwnshipState,
    target: &TargetTruth,
) -> Option<f64> {
    let parts = silhouette(camera, heading_rad(own), own, target);
    let (mut min, mut max) = (
        (f64::INFINITY, f64::INFINITY),
        (f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for p in &parts {
        min = (min.0.min(p.min.0), min.1.min(p.min.1));
        max = (max.0.max(p.max.0), max.1.max(p.max.1));
    }
    (!parts.is_empty()).then(|| (max.0 - min.0).max(max.1 - min.1))
}

/// A target at `position_ned_m` flying at `velocity_ned_mps` (helper for
/// tests, benches and calibration).
pub fn target_at(
    position_ned_m: Point3<f64>,
    velocity_ned_mps: Vector3<f64>,
    wingspan_m: f64,
) -> TargetTruth {
    TargetTruth {
        position_ned_m,
        velocity_ned_mps,
        wingspan_m,
        adsb_equipped: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn own_north() -> OwnshipState {
        OwnshipState::new(Point3::origin(), Vector3::new(10.0, 0.0, 0.0))
    }

    fn quiet_scene() -> SceneOptions {
        SceneOptions {
            cloud_amplitude_grey: 0.0,
            noise_sigma_grey: 0.0,
            visibility_m: f64::INFINITY,
            ..SceneOptions::default()
        }
    }

    /// Sum over the frame of (background − pixel), grey levels.
    fn darkening(frame: &GrayImage, sky: &Sky) -> f64 {
        frame
            .enumerate_pixels()
            .map(|(x, y, p)| sky.background_grey(x, y).unwrap_or(0.0).round() - f64::from(p[0]))
            .sum()
    }

    #[test]
    fn quantile_matches_known_values() {
        assert_relative_eq!(normal_quantile(0.5), 0.0, epsilon = 1e-9);
        assert_relative_eq!(normal_quantile(0.975), 1.959_964, epsilon = 1e-6);
        assert_relative_eq!(normal_quantile(0.001), -3.090_232, epsilon = 1e-6);
    }

    #[test]
    fn sky_has_its_gradient_and_clouds() {
        let cam = ImageCamera::default();
        let scene = SceneOptions::default();
        let sky = Sky::new(&cam, &scene, 7).unwrap();
        let clear = Sky::new(
            &cam,
            &SceneOptions {
                cloud_amplitude_grey: 0.0,
                ..scene
            },
            7,
        )
        .unwrap();
        assert_relative_eq!(clear.background_grey(0, 0).unwrap(), 165.0, epsilon = 0.1);
        assert_relative_eq!(clear.background_grey(5, 719).unwrap(), 205.0, epsilon = 0.1);
        // Clouds brighten some of the sky, never darken it, and cover about
        // the requested fraction.
        let mut cloudy = 0usize;
        for y in (0..720).step_by(4) {
            for x in (0..1280).step_by(4) {
                let d = sky.background_grey(x, y).unwrap() - clear.background_grey(x, y).unwrap();
                assert!((-1e-3..=20.0 + 1e-3).contains(&d), "{d}");
                if d > 10.0 {
                    cloudy += 1;
                }
            }
        }
        let fraction = cloudy as f64 / (320.0 * 180.0);
        assert!((0.15..0.7).contains(&fraction), "cloud fraction {fraction}");
        // Seeded: the same seed, the same sky; another, another.
        assert_eq!(sky, Sky::new(&cam, &scene, 7).unwrap());
        assert_ne!(sky, Sky::new(&cam, &scene, 8).unwrap());
    }

    #[test]
    fn noise_has_its_sigma() {
        let cam = ImageCamera::default();
        let scene = SceneOptions {
            cloud_amplitude_grey: 0.0,
            ..SceneOptions::default()
        };
        let sky = Sky::new(&cam, &scene, 1).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let frame = render_frame(&cam, &sky, &own_north(), &[], &mut rng).unwrap();
        let (mut sum, mut sum2, mut n) = (0.0, 0.0, 0.0);
        for (x, y, p) in frame.enumerate_pixels() {
            let d = f64::from(p[0]) - sky.background_grey(x, y).unwrap();
            sum += d;
            sum2 += d * d;
            n += 1.0;
        }
        let mean = sum / n;
        let sd = (sum2 / n - mean * mean).sqrt();
        assert!(mean.abs() < 0.02, "{mean}");
        // 3 grey levels plus the 1/√12 of 8-bit rounding.
        assert_relative_eq!(sd, (9.0f64 + 1.0 / 12.0).sqrt(), epsilon = 0.02);
    }

    #[test]
    fn silhouette_area_matches_the_box_model() {
        // Seen from above at 200 m (ownship looking north, target 200 m
        // ahead is seen from the side if flying east; from the front if
        // flying south).
        let cam = ImageCamera::default();
        let sky = Sky::new(&cam, &quiet_scene(), 1).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let range_m: f64 = 200.0;
        let px_m = range_m / cam.focal_length_px();
        let contrast = 40.0;
        let area_m2 = |velocity: Vector3<f64>, rng: &mut ChaCha8Rng| {
            let t = target_at(Point3::new(range_m, 0.0, 0.0), velocity, 10.0);
            let frame = render_frame(&cam, &sky, &own_north(), &[t], rng).unwrap();
            darkening(&frame, &sky) / contrast * px_m * px_m
        };
        // Head-on: fuselage 1.2 × 1.2 m, wing 10 × 0.2 m, tail 3.4 × 0.15 m,
        // fin 0.15 × 1.5 m; overlaps make it slightly less than the sum.
        let head_on = area_m2(Vector3::new(-50.0, 0.0, 0.0), &mut rng);
        assert!((3.0..4.2).contains(&head_on), "head-on {head_on} m²");
        // Side: fuselage 8 × 1.2, fin 1 × 1.5, wing 1.4 × 0.2.
        let side = area_m2(Vector3::new(0.0, 50.0, 0.0), &mut rng);
        assert!((9.5..12.5).contains(&side), "side {side} m²");
    }

    #[test]
    fn sub_pixel_targets_dim_in_proportion_to_their_area() {
        // Without noise, the total darkening is the projected area times the
        // contrast, down to a small fraction of a pixel.
        let cam = ImageCamera::default();
        let sky = Sky::new(&cam, &quiet_scene(), 1).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let own = own_north();
        let at = |r: f64| {
            target_at(
                Point3::new(r, 3.0, -2.0),
                Vector3::new(0.0, 40.0, 0.0),
                10.0,
            )
        };
        let near = darkening(
            &render_frame(&cam, &sky, &own, &[at(1000.0)], &mut rng).unwrap(),
            &sky,
        );
        let far = darkening(
            &render_frame(&cam, &sky, &own, &[at(4000.0)], &mut rng).unwrap(),
            &sky,
        );
        assert!(near > 0.0 && far > 0.0);
        // Area ∝ 1/r²: 16× less at four times the range. (Rounding to grey
        // levels costs up to half a level per touched pixel.)
        assert_relative_eq!(near / far, 16.0, max_relative = 0.25);
    }

    #[test]
    fn only_the_bounding_box_is_touched() {
        let cam = ImageCamera::default();
        let sky = Sky::new(&cam, &quiet_scene(), 1).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let own = own_north();
        let target = target_at(
            Point3::new(500.0, 0.0, 0.0),
            Vector3::new(0.0, 40.0, 0.0),
            10.0,
        );
        let frame = render_frame(&cam, &sky, &own, &[target], &mut rng).unwrap();
        let extent = projected_extent_px(&cam, &own, &target).unwrap();
        assert_relative_eq!(
            extent,
            8.0 / 500.0 * cam.focal_length_px(),
            max_relative = 0.05
        );
        for (x, y, p) in frame.enumerate_pixels() {
            let b = sky.background_grey(x, y).unwrap().round();
            let dx = (f64::from(x) + 0.5 - 640.0).abs();
            let dy = (f64::from(y) + 0.5 - 360.0).abs();
            if dx > extent || dy > extent {
                assert_eq!(f64::from(p[0]), b, "({x}, {y})");
            }
        }
        assert!(frame.get_pixel(640, 360)[0] < 200);
    }

    #[test]
    fn targets_behind_or_outside_are_not_drawn_and_sizes_must_match() {
        let cam = ImageCamera::default();
        let sky = Sky::new(&cam, &quiet_scene(), 1).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let own = own_north();
        let behind = target_at(Point3::new(-300.0, 0.0, 0.0), Vector3::zeros(), 10.0);
        let aside = target_at(Point3::new(100.0, 1000.0, 0.0), Vector3::zeros(), 10.0);
        let frame = render_frame(&cam, &sky, &own, &[behind, aside], &mut rng).unwrap();
        assert_eq!(darkening(&frame, &sky), 0.0);
        let small = ImageCamera {
            width_px: 64,
            height_px: 48,
            ..cam
        };
        assert!(matches!(
            render_frame(&small, &sky, &own, &[], &mut rng),
            Err(VisionError::SizeMismatch { .. })
        ));
        assert!(
            Sky::new(
                &cam,
                &SceneOptions {
                    noise_sigma_grey: -1.0,
                    ..SceneOptions::default()
                },
                0
            )
            .is_err()
        );
    }
}
