//! Stereo VME (Sect. 5): each stage on one synthetic 640x480 pair and the whole pair.
//!
//! Stages: the Harris response; detection (Harris, non-maximum suppression, the grid, sub-pixel
//! refinement); the integral images of a pair; stereo matching (ZNCC along the row, left-right
//! check); temporal tracking between consecutive left images; RANSAC and the two-view refinement of
//! the motion; and `StereoVme::process` of a third pair after two (so the constant-velocity
//! prediction is in use, as in a run).
//!
//! The scene is rendered here, deterministically, by casting rays from the rectified pair (the
//! camera of `models/solero.xml`: fovy 45°, baseline 0.10 m, 0.35 m above flat ground) into a
//! textured ground plane and a wall 2 m ahead; the textures are value noise fixed to the surfaces,
//! so every view of a point sees the same grey level. The camera moves by a known motion between
//! frames (4 cm forward, 5 mm right, 0.5° of yaw), so the estimate can be compared with the truth.

mod common;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use nalgebra::{Matrix3, Rotation3, Vector3};
use solero_core::vision::features::{detect, harris_response, Detector};
use solero_core::vision::stereo::{match_corners, Prepared};
use solero_core::vision::track::match_frames;
use solero_core::vision::{estimate_motion, GrayImage, StereoCamera, StereoVme, VmeParams};
use std::hint::black_box;

const WIDTH: usize = 640;
const HEIGHT: usize = 480;
const BASELINE_M: f64 = 0.10;
/// The camera's height above the ground (the ground is the plane y = this, vision axes).
const GROUND_Y_M: f64 = 0.35;
/// Distance of the wall (the plane z = this) from the first camera.
const WALL_Z_M: f64 = 2.0;

fn camera() -> StereoCamera {
    let f = (HEIGHT as f64 / 2.0) / 22.5f64.to_radians().tan();
    StereoCamera::new(
        f,
        f,
        (WIDTH as f64 - 1.0) / 2.0,
        (HEIGHT as f64 - 1.0) / 2.0,
        BASELINE_M,
        WIDTH,
        HEIGHT,
    )
    .expect("a valid camera")
}

/// The motion `prev_from_curr` of the left camera between consecutive frames.
fn step_motion() -> (Matrix3<f64>, Vector3<f64>) {
    let r = Rotation3::from_axis_angle(&Vector3::y_axis(), 0.5f64.to_radians()).into_inner();
    (r, Vector3::new(0.005, 0.0, 0.04))
}

/// A uniform number in [0, 1) for a lattice point (SplitMix64 of its coordinates).
fn lattice(ix: i64, iy: i64, seed: u64) -> f64 {
    let mut z = (ix as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (iy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ seed.wrapping_mul(0x1656_67B1_9E37_79F9);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Value noise: the lattice values interpolated with a smooth step.
fn noise(x: f64, y: f64, seed: u64) -> f64 {
    let (x0, y0) = (x.floor(), y.floor());
    let smooth = |t: f64| t * t * (3.0 - 2.0 * t);
    let (sx, sy) = (smooth(x - x0), smooth(y - y0));
    let (ix, iy) = (x0 as i64, y0 as i64);
    let top = lattice(ix, iy, seed) * (1.0 - sx) + lattice(ix + 1, iy, seed) * sx;
    let bottom = lattice(ix, iy + 1, seed) * (1.0 - sx) + lattice(ix + 1, iy + 1, seed) * sx;
    top * (1.0 - sy) + bottom * sy
}

/// Two octaves of noise on a surface's coordinates (m), in [0, 1].
fn texture(a: f64, b: f64, coarse_m: f64, fine_m: f64, seed: u64) -> f64 {
    0.6 * noise(a / coarse_m, b / coarse_m, seed) + 0.4 * noise(a / fine_m, b / fine_m, seed + 1)
}

/// The grey level seen along the ray `origin + s dir` (world frame = the first left camera's).
fn shade(origin: &Vector3<f64>, dir: &Vector3<f64>) -> f64 {
    let ground = (dir.y > 0.0).then(|| (GROUND_Y_M - origin.y) / dir.y);
    let wall = (WALL_Z_M - origin.z) / dir.z;
    match ground {
        Some(s) if s > 0.0 && s < wall => {
            let p = origin + dir * s;
            30.0 + 200.0 * texture(p.x, p.z, 0.06, 0.025, 1)
        }
        _ => {
            let p = origin + dir * wall;
            40.0 + 180.0 * texture(p.x, p.y, 0.04, 0.015, 7)
        }
    }
}

/// One grey image of the camera at `world_from_cam` (2x2 samples per pixel).
fn render(cam: &StereoCamera, rotation: &Matrix3<f64>, origin: &Vector3<f64>) -> Vec<u8> {
    let mut img = Vec::with_capacity(WIDTH * HEIGHT);
    for v in 0..HEIGHT {
        for u in 0..WIDTH {
            let mut sum = 0.0;
            for (du, dv) in [(-0.25, -0.25), (0.25, -0.25), (-0.25, 0.25), (0.25, 0.25)] {
                let d = Vector3::new(
                    (u as f64 + du - cam.cx) / cam.fx,
                    (v as f64 + dv - cam.cy) / cam.fy,
                    1.0,
                );
                sum += shade(origin, &(rotation * d));
            }
            img.push((sum / 4.0).round().clamp(0.0, 255.0) as u8);
        }
    }
    img
}

/// `n` stereo pairs (left, right) along the constant motion.
fn frames(cam: &StereoCamera, n: usize) -> Vec<(Vec<u8>, Vec<u8>)> {
    let (dr, dt) = step_motion();
    let (mut r, mut c) = (Matrix3::identity(), Vector3::zeros());
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let right_origin = c + r * Vector3::new(BASELINE_M, 0.0, 0.0);
        out.push((render(cam, &r, &c), render(cam, &r, &right_origin)));
        c += r * dt;
        r *= dr;
    }
    out
}

fn img(data: &[u8]) -> GrayImage<'_> {
    GrayImage::contiguous(data, WIDTH, HEIGHT).expect("image size")
}

fn bench(c: &mut Criterion) {
    let cam = camera();
    let params = VmeParams::default();
    let pairs = frames(&cam, 3);
    let (l1, r1) = (img(&pairs[1].0), img(&pairs[1].1));
    let (l2, r2) = (img(&pairs[2].0), img(&pairs[2].1));
    let process_all = || {
        let mut vme = StereoVme::new(cam, params).expect("valid parameters");
        for (k, (l, r)) in pairs[..2].iter().enumerate() {
            vme.process(k as f64 * 0.5, &img(l), &img(r)).expect("pair");
        }
        vme
    };

    // The inputs of each stage, as `StereoVme::process` builds them.
    let (lp1, rp1, lp2, rp2) = (
        Prepared::new(l1),
        Prepared::new(r1),
        Prepared::new(l2),
        Prepared::new(r2),
    );
    let stereo_points = |lp: &Prepared<'_>, rp: &Prepared<'_>| {
        let corners = detect(&lp.img, &params.detector);
        let obs = match_corners(lp, rp, &corners, &params.stereo);
        corners
            .iter()
            .zip(obs)
            .filter_map(|(c, o)| o.map(|o| ((c.x, c.y), o)))
            .unzip::<_, _, Vec<_>, Vec<_>>()
    };
    let (pts1, obs1) = stereo_points(&lp1, &rp1);
    let (pts2, obs2) = stereo_points(&lp2, &rp2);
    let corners2 = detect(&l2, &params.detector);
    // Where the previous points go under the true motion (what the constant-velocity prediction
    // gives in steady state).
    let (dr, dt) = step_motion();
    let predicted: Vec<(f64, f64)> = obs1
        .iter()
        .zip(&pts1)
        .map(|(o, &(x, y))| {
            cam.triangulate(o, params.stereo.min_disparity)
                .and_then(|p| cam.project(&(dr.transpose() * (p - dt))))
                .map_or((x as f64, y as f64), |q| (q[0], q[2]))
        })
        .collect();
    let radius = params.track.search_radius_px;
    let tracks = match_frames(&lp1, &pts1, &predicted, &lp2, &pts2, &params.track, radius);
    let oa: Vec<[f64; 3]> = tracks.iter().map(|&(i, _)| obs1[i]).collect();
    let ob: Vec<[f64; 3]> = tracks.iter().map(|&(_, j)| obs2[j]).collect();
    let mut vme = process_all();
    let e = vme.process(1.0, &l2, &r2).expect("pair");
    eprintln!(
        "synthetic pair: {} corners, {} stereo, {} tracked; whole pair: ok {}, {} inliers, \
         translation error {:.2} mm, rotation error {:.4}°",
        corners2.len(),
        pts2.len(),
        tracks.len(),
        e.ok,
        e.n_inliers,
        (e.translation - dt).norm() * 1e3,
        (((e.rotation.transpose() * dr).trace() - 1.0) / 2.0)
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees(),
    );

    let mut group = c.benchmark_group("vision");
    group.bench_function("harris_response", |b| {
        b.iter(|| {
            harris_response(
                black_box(&l2),
                params.detector.harris_k,
                params.detector.window_radius,
            )
        })
    });
    group.bench_function("detect", |b| {
        b.iter(|| detect(black_box(&l2), &params.detector))
    });
    let mut detector = Detector::default();
    let mut found = Vec::new();
    group.bench_function("detect_buffers_kept", |b| {
        b.iter(|| {
            detector.detect_into(black_box(&l2), &params.detector, &mut found);
            found.len()
        })
    });
    group.bench_function("integral_images_pair", |b| {
        b.iter(|| (Prepared::new(black_box(l2)), Prepared::new(black_box(r2))))
    });
    group.bench_function("stereo_match", |b| {
        b.iter(|| match_corners(&lp2, &rp2, black_box(&corners2), &params.stereo))
    });
    group.bench_function("track", |b| {
        b.iter(|| {
            match_frames(
                &lp1,
                &pts1,
                black_box(&predicted),
                &lp2,
                &pts2,
                &params.track,
                radius,
            )
        })
    });
    group.bench_function("motion_ransac_refine", |b| {
        b.iter(|| estimate_motion(black_box(&oa), &ob, &cam, &params.motion).expect("inputs agree"))
    });
    group.bench_function("whole_pair", |b| {
        b.iter_batched(
            process_all,
            |mut vme| {
                let e = vme.process(1.0, &l2, &r2).expect("pair");
                (vme, e)
            },
            BatchSize::PerIteration,
        )
    });
    group.bench_function("whole_pair_two_threads", |b| {
        b.iter_batched(
            || {
                let mut vme = process_all();
                vme.set_threads(2);
                vme
            },
            |mut vme| {
                let e = vme.process(1.0, &l2, &r2).expect("pair");
                (vme, e)
            },
            BatchSize::PerIteration,
        )
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = common::quick();
    targets = bench
}
criterion_main!(benches);
