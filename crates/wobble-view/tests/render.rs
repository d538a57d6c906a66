//! Rendering a built-in scene offscreen, with both renderers. The CPU renderer needs no driver,
//! so its tests run on every machine. The GPU renderer's run on whatever wgpu adapter the machine
//! has (Mesa's lavapipe where there is no GPU): `.ci/run` installs lavapipe and sets
//! `WOBBLE_RENDER_TESTS=required`, so there a missing adapter fails them; elsewhere a machine
//! with no Vulkan driver skips them with a message.

use wobble_engine::architectures::Arch;
use wobble_engine::ecs::SimulationOptions;
use wobble_view::bevy::prelude::Vec3;
use wobble_view::{CpuReason, Frames, RenderOptions, Renderer, RendererChoice, WobbleScene, render_frames};

fn can_render_on_a_gpu() -> bool {
    let required = std::env::var("WOBBLE_RENDER_TESTS").is_ok_and(|v| v == "required");
    if !required && !wobble_view::adapter::vulkan_driver_installed() {
        eprintln!("skipped: no Vulkan driver (install mesa-vulkan-drivers, or set WOBBLE_RENDER_TESTS=required)");
        return false;
    }
    true
}

const WIDTH: u32 = 320;
const HEIGHT: u32 = 192;
/// Scene frames between the two images.
const STEP: u32 = 30;

/// Two images, before the scene moves and half a second later, from a still camera (so that the
/// bodies' motion shows on screen).
const TWO_STILL_FRAMES: RenderOptions = RenderOptions {
    frames: 2,
    step: STEP,
    width: WIDTH,
    height: HEIGHT,
    follow: false,
};

/// `stairs` before it moves and half a second later, from a still camera.
fn stairs(renderer: &Renderer) -> Frames {
    let mut reported = Vec::new();
    let frames = render_frames(
        WobbleScene::builtin("stairs").unwrap(),
        &TWO_STILL_FRAMES,
        renderer,
        |n| reported.push(n),
    )
    .expect("render");
    assert_eq!(reported, vec![1, 2]);
    frames
}

/// The pixel's colour.
fn rgb(frames: &Frames, index: usize, x: u32, y: u32) -> [i32; 3] {
    let at = 4 * (y * frames.width + x) as usize;
    let image = &frames.images[index];
    [image[at], image[at + 1], image[at + 2]].map(i32::from)
}

/// Pixels that differ clearly from the background (the top-left pixel's colour).
fn foreground(frames: &Frames, index: usize) -> usize {
    let background = rgb(frames, index, 0, 0);
    (0..frames.height)
        .flat_map(|y| (0..frames.width).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let c = rgb(frames, index, x, y);
            (0..3).map(|i| (c[i] - background[i]).abs()).sum::<i32>() > 40
        })
        .count()
}

/// Whether a pixel has the first body's colour (red-orange; the boxes are grey, the background
/// near white).
fn is_body(c: [i32; 3]) -> bool {
    c[0] > c[1] + 40 && c[0] > c[2] + 40
}

/// Pixels of the body's colour.
fn body_pixels(frames: &Frames, index: usize) -> Vec<(u32, u32)> {
    (0..frames.height)
        .flat_map(|y| (0..frames.width).map(move |x| (x, y)))
        .filter(|&(x, y)| is_body(rgb(frames, index, x, y)))
        .collect()
}

fn centroid(pixels: &[(u32, u32)]) -> (f64, f64) {
    let n = pixels.len().max(1) as f64;
    let (sx, sy) = pixels
        .iter()
        .fold((0.0, 0.0), |(sx, sy), &(x, y)| (sx + x as f64, sy + y as f64));
    (sx / n, sy / n)
}

/// The body's points at frame 0 and after [`STEP`] frames, simulated by the engine alone.
fn body_points() -> [Vec<Vec3>; 2] {
    let model = WobbleScene::builtin("stairs").unwrap().model;
    let mut sim = Arch::default().build(&model, SimulationOptions::default());
    let points = |sim: &dyn wobble_engine::architectures::Architecture| {
        sim.state().bodies[0]
            .positions
            .iter()
            .map(|p| Vec3::from_array(*p))
            .collect()
    };
    let before = points(sim.as_ref());
    for _ in 0..STEP {
        sim.step_frame().unwrap();
    }
    [before, points(sim.as_ref())]
}

/// What a person would check: neither image is blank, the body shows in its colour where its
/// points project, and it has moved down the stairs between the two images.
fn assert_a_visible_body_that_moves(frames: &Frames) {
    assert_eq!(frames.images.len(), 2);
    assert!((frames.times[1] - 0.5).abs() < 1e-3, "{:?}", frames.times);
    for (i, points) in body_points().iter().enumerate() {
        assert_eq!(frames.images[i].len(), (WIDTH * HEIGHT * 4) as usize, "frame {i}");
        let shown = foreground(frames, i);
        assert!(
            shown > (WIDTH * HEIGHT / 50) as usize,
            "frame {i}: only {shown} pixels differ from the background"
        );
        // Where each point projects, the body's colour shows (within a pixel, for points on the
        // silhouette's anti-aliased edge).
        let camera = frames.cameras[i];
        let mut on_body = 0;
        for &p in points {
            let at = camera
                .project(p, WIDTH, HEIGHT)
                .expect("the body is in front of the camera");
            let (x, y) = (at.x as i64, at.y as i64);
            let near = (-1..=1).flat_map(|dy| (-1..=1).map(move |dx| (x + dx, y + dy)));
            if near
                .filter(|&(x, y)| (0..WIDTH as i64).contains(&x) && (0..HEIGHT as i64).contains(&y))
                .any(|(x, y)| is_body(rgb(frames, i, x as u32, y as u32)))
            {
                on_body += 1;
            }
        }
        assert!(
            on_body * 100 >= points.len() * 95,
            "frame {i}: only {on_body} of {} points project onto the body's colour",
            points.len()
        );
    }
    let (before, after) = (centroid(&body_pixels(frames, 0)), centroid(&body_pixels(frames, 1)));
    let moved = ((after.0 - before.0).powi(2) + (after.1 - before.1).powi(2)).sqrt();
    assert!(
        moved > 10.0,
        "the body moved only {moved:.1} pixels on screen: {before:?} -> {after:?}"
    );
    // It fell: lower on screen (image rows grow downwards).
    assert!(after.1 > before.1, "{before:?} -> {after:?}");
}

#[test]
fn the_cpu_renderer_draws_stairs_with_a_visible_body_that_moves() {
    assert_a_visible_body_that_moves(&stairs(&Renderer::Cpu(CpuReason::Asked)));
}

#[test]
fn the_gpu_renderer_draws_stairs_with_a_visible_body_that_moves() {
    if !can_render_on_a_gpu() {
        return;
    }
    let renderer = Renderer::choose(RendererChoice::Gpu).expect("a graphics adapter");
    assert_a_visible_body_that_moves(&stairs(&renderer));
}

#[test]
fn both_renderers_draw_the_same_picture() {
    if !can_render_on_a_gpu() {
        return;
    }
    let gpu = stairs(&Renderer::choose(RendererChoice::Gpu).expect("a graphics adapter"));
    let cpu = stairs(&Renderer::Cpu(CpuReason::Asked));
    for i in 0..2 {
        let (a, b) = (&gpu.images[i], &cpu.images[i]);
        let mean_difference = a.iter().zip(b).map(|(&x, &y)| f64::from(x.abs_diff(y))).sum::<f64>() / a.len() as f64;
        let (body_gpu, body_cpu) = (body_pixels(&gpu, i), body_pixels(&cpu, i));
        let on_gpu: std::collections::HashSet<_> = body_gpu.iter().collect();
        let shared = body_cpu.iter().filter(|p| on_gpu.contains(p)).count();
        let overlap = shared as f64 / (body_gpu.len() + body_cpu.len() - shared) as f64;
        eprintln!("frame {i}: mean difference {mean_difference:.2} levels, body overlap {overlap:.3}");
        assert!(overlap > 0.9, "frame {i}: the body's pixels overlap only {overlap:.3}");
        assert!(
            mean_difference < 8.0,
            "frame {i}: the images differ by {mean_difference:.2} levels on average"
        );
    }
}

#[test]
fn a_gif_holds_every_frame_in_one_palette_close_to_the_images() {
    let (width, height) = (64u32, 40u32);
    // A soft grey gradient (like a lit floor) with a red square moving across it.
    let image = |shift: u32| -> Vec<u8> {
        (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .flat_map(|(x, y)| {
                if (shift..shift + 12).contains(&x) && (10..22).contains(&y) {
                    [230, 90, 64, 255]
                } else {
                    let g = 150 + (y * 40 / height) as u8;
                    [g, g + 3, g + 8, 255]
                }
            })
            .collect()
    };
    let frames = Frames {
        width,
        height,
        times: vec![0.0, 0.1, 0.2],
        images: vec![image(4), image(20), image(40)],
        cameras: Vec::new(),
        draw_seconds: Vec::new(),
        simulate_seconds: Vec::new(),
        remesh_seconds: Vec::new(),
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("test.gif");
    wobble_view::write_gif(&frames, &path, 5).unwrap();
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options.read_info(std::fs::File::open(&path).unwrap()).unwrap();
    assert!(decoder.global_palette().is_some(), "one palette for every frame");
    let mut decoded = 0;
    while let Some(frame) = decoder.read_next_frame().unwrap() {
        assert_eq!((u32::from(frame.width), u32::from(frame.height)), (width, height));
        assert!(frame.palette.is_none(), "frame {decoded} brings a palette of its own");
        assert_eq!(frame.delay, 5);
        let original = &frames.images[decoded];
        let differences: Vec<u32> = frame
            .buffer
            .chunks_exact(4)
            .zip(original.chunks_exact(4))
            .map(|(a, b)| (0..3).map(|c| u32::from(a[c].abs_diff(b[c]))).sum())
            .collect();
        let mean = differences.iter().sum::<u32>() as f64 / differences.len() as f64;
        // About a level per channel: the palette follows the slow gradient.
        assert!(mean < 3.0, "frame {decoded}: off by {mean:.1} levels on average");
        // The red square is red where it is.
        let at = |x: u32, y: u32| &frame.buffer[4 * (y * width + x) as usize..][..3];
        let square = [4, 20, 40][decoded] + 6;
        assert!(
            at(square, 16)[0] > 200 && at(square, 16)[1] < 130,
            "{:?}",
            at(square, 16)
        );
        decoded += 1;
    }
    assert_eq!(decoded, 3);
}

/// A body resting on a ball above a slope, a turned box beside it, seen from a still camera; with
/// the shaped colliders or, for comparison, without them.
fn shaped_scene(with_colliders: bool) -> WobbleScene {
    let colliders = "ShapedCollider(shape: Plane(normal: (0.0, 1.0, 0.0), offset: 0.0), rotation: AxisAngle(axis: (0.0, 0.0, 1.0), degrees: 10.0)),
        ShapedCollider(shape: Sphere(radius: 0.2), position: (0.0, 0.4, 0.0)),
        ShapedCollider(shape: Box(half_extents: (0.1, 0.3, 0.1)), position: (0.5, 0.3, 0.0), rotation: AxisAngle(axis: (0.0, 1.0, 0.0), degrees: 30.0))";
    let text = format!(
        "Scene(bodies: [Body(shape: Lattice(counts: (4, 4, 4), spacing: 0.05), position: (0.0, 0.8, 0.0))], shaped_colliders: [{}])",
        if with_colliders { colliders } else { "" }
    );
    let origin = wobble_engine::scene::SceneOrigin::File("shapes.ron".into());
    WobbleScene::new(wobble_engine::scene::parse_scene(&text, &origin).unwrap().model)
}

fn render_shaped(with_colliders: bool, renderer: &Renderer) -> Frames {
    render_frames(shaped_scene(with_colliders), &TWO_STILL_FRAMES, renderer, |_| {}).expect("render")
}

#[test]
fn both_renderers_draw_the_shaped_colliders_alike() {
    let cpu = render_shaped(true, &Renderer::Cpu(CpuReason::Asked));
    let bare = render_shaped(false, &Renderer::Cpu(CpuReason::Asked));
    // The plane covers the lower part of the picture, the ball and the box stand on it.
    let (drawn, without) = (foreground(&cpu, 0), foreground(&bare, 0));
    assert!(
        drawn > without + (WIDTH * HEIGHT / 4) as usize,
        "{drawn} foreground pixels against {without}"
    );
    // The body rests on the ball half a second later, where without it it has fallen lower or
    // out of the picture.
    let (resting, falling) = (body_pixels(&cpu, 1), body_pixels(&bare, 1));
    assert!(!resting.is_empty(), "the body is in the picture");
    if !falling.is_empty() {
        let (on_ball, fallen) = (centroid(&resting), centroid(&falling));
        assert!(
            on_ball.1 + 20.0 < fallen.1,
            "the body is at {on_ball:?} on the ball, {fallen:?} without it"
        );
    }
    if !can_render_on_a_gpu() {
        return;
    }
    let gpu = render_shaped(
        true,
        &Renderer::choose(RendererChoice::Gpu).expect("a graphics adapter"),
    );
    for i in 0..2 {
        let (a, b) = (&gpu.images[i], &cpu.images[i]);
        let mean_difference = a.iter().zip(b).map(|(&x, &y)| f64::from(x.abs_diff(y))).sum::<f64>() / a.len() as f64;
        assert!(
            mean_difference < 8.0,
            "frame {i}: the images differ by {mean_difference:.2} levels on average"
        );
    }
}
