//! Headless rendering of a built-in scene on whatever wgpu adapter the machine has (Mesa's
//! lavapipe where there is no GPU). `.ci/run` installs lavapipe and sets
//! `WOBBLE_RENDER_TESTS=required`, so there a missing adapter fails the test; elsewhere a machine
//! with no Vulkan driver at all skips it with a message.

use wobble_view::{Frames, RenderOptions, WobbleScene, render_frames};

fn can_render() -> bool {
    let required = std::env::var("WOBBLE_RENDER_TESTS").is_ok_and(|v| v == "required");
    if !required && !wobble_view::adapter::vulkan_driver_installed() {
        eprintln!("skipped: no Vulkan driver (install mesa-vulkan-drivers, or set WOBBLE_RENDER_TESTS=required)");
        return false;
    }
    true
}

/// Pixels that differ clearly from the background (the top-left pixel's colour).
fn foreground(frames: &Frames, index: usize) -> Vec<(u32, u32)> {
    let image = &frames.images[index];
    let background = &image[0..4];
    let mut pixels = Vec::new();
    for y in 0..frames.height {
        for x in 0..frames.width {
            let at = 4 * (y * frames.width + x) as usize;
            let diff: i32 = (0..3)
                .map(|c| (image[at + c] as i32 - background[c] as i32).abs())
                .sum();
            if diff > 40 {
                pixels.push((x, y));
            }
        }
    }
    pixels
}

/// Pixels of the body's colour (the first body is drawn red-orange, the boxes grey).
fn body_pixels(frames: &Frames, index: usize) -> Vec<(u32, u32)> {
    let image = &frames.images[index];
    let mut pixels = Vec::new();
    for y in 0..frames.height {
        for x in 0..frames.width {
            let at = 4 * (y * frames.width + x) as usize;
            let (r, g, b) = (image[at] as i32, image[at + 1] as i32, image[at + 2] as i32);
            if r > g + 40 && r > b + 40 {
                pixels.push((x, y));
            }
        }
    }
    pixels
}

fn centroid(pixels: &[(u32, u32)]) -> (f64, f64) {
    let n = pixels.len().max(1) as f64;
    let (sx, sy) = pixels
        .iter()
        .fold((0.0, 0.0), |(sx, sy), &(x, y)| (sx + x as f64, sy + y as f64));
    (sx / n, sy / n)
}

#[test]
fn stairs_renders_a_visible_body_that_moves() {
    if !can_render() {
        return;
    }
    let scene = WobbleScene::builtin("stairs").unwrap();
    let options = RenderOptions {
        frames: 2,
        step: 30,
        width: 320,
        height: 192,
        // A still camera, so the body's motion shows on screen.
        follow: false,
    };
    let mut reported = Vec::new();
    let frames = render_frames(scene, &options, |n| reported.push(n)).expect("render");
    assert_eq!(reported, vec![1, 2]);
    assert_eq!(frames.images.len(), 2);
    for (i, image) in frames.images.iter().enumerate() {
        assert_eq!(image.len(), 320 * 192 * 4, "frame {i}");
        // Not blank: the body and the steps stand out from the background.
        let shown = foreground(&frames, i).len();
        assert!(
            shown > 320 * 192 / 50,
            "frame {i}: only {shown} pixels differ from the background"
        );
        let body = body_pixels(&frames, i).len();
        assert!(body > 100, "frame {i}: the body covers only {body} pixels");
    }
    assert!((frames.times[1] - 0.5).abs() < 1e-3, "{:?}", frames.times);
    let (before, after) = (centroid(&body_pixels(&frames, 0)), centroid(&body_pixels(&frames, 1)));
    let moved = ((after.0 - before.0).powi(2) + (after.1 - before.1).powi(2)).sqrt();
    assert!(
        moved > 10.0,
        "the body moved only {moved:.1} pixels on screen: {before:?} -> {after:?}"
    );
    // It fell: lower on screen (image rows grow downwards).
    assert!(after.1 > before.1, "{before:?} -> {after:?}");
}
