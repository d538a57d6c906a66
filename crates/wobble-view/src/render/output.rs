//! Writing rendered frames: an animated GIF (one palette for every frame, so colours do not
//! flicker between frames) or a folder of PNGs.

use std::fs;
use std::path::{Path, PathBuf};

use quantette::color_space::{oklab_to_srgb8, srgb8_to_oklab_par};
use quantette::deps::palette::{Oklab, Srgb};
use quantette::kmeans::{Kmeans, KmeansOptions};
use quantette::wu::{BinnerF32x3, WuF32x3};
use quantette::{ImageRef, PaletteBuf, PaletteSize, Pipeline, QuantizeMethod};

use super::{Frames, RenderError};

/// Pixels sampled from the frames to choose the GIF's palette: enough for every colour of the
/// scene, few enough that choosing takes a few milliseconds.
const PALETTE_SAMPLE_PIXELS: usize = 1 << 18;

/// Writes the frames as an animated GIF, `delay_cs` hundredths of a second apart, looping. The
/// palette is chosen once for all frames from pixels spread over every frame (see
/// `gif_palette`), and each pixel is mapped to its nearest colour there, so nothing flickers
/// between frames.
pub fn write_gif(frames: &Frames, path: &Path, delay_cs: u16) -> Result<(), RenderError> {
    let (file, encode) = (create(path)?, encode_error(path));
    let (w, h) = (frames.width as u16, frames.height as u16);
    let palette = gif_palette(frames)?;
    // The GIF's one palette: the colours every frame is mapped to, converted as the mapping
    // converts them, so the indices agree.
    let global: Vec<u8> = oklab_to_srgb8(&palette)
        .iter()
        .flat_map(|c| [c.red, c.green, c.blue])
        .collect();
    // Frames repeat few colours (the background, flat boxes), so each distinct colour is
    // mapped once.
    let mapping = Pipeline::new()
        .quantize_method(QuantizeMethod::from(palette))
        .ditherer(None)
        .dedup(true)
        .parallel(true);
    let mut encoder = gif::Encoder::new(file, w, h, &global).map_err(|e| encode(e.to_string()))?;
    encoder
        .set_repeat(gif::Repeat::Infinite)
        .map_err(|e| encode(e.to_string()))?;
    for image in &frames.images {
        let pixels = rgb_pixels(image);
        let image = ImageRef::new(frames.width, frames.height, pixels.as_slice()).map_err(|e| encode(e.to_string()))?;
        let indexed = mapping.clone().input_image(image).output_oklab_indexed_image();
        let frame = gif::Frame {
            width: w,
            height: h,
            buffer: indexed.indices().into(),
            delay: delay_cs,
            ..gif::Frame::default()
        };
        encoder.write_frame(&frame).map_err(|e| encode(e.to_string()))?;
    }
    Ok(())
}

/// Bins of the palette's first guess along Oklab's lightness, a and b: four times
/// `quantette`'s default along the lightness and twice along the others, so the slow gradients of
/// lit surfaces (a floor's few levels of grey over half the image) get colours of their own.
type PaletteBinner = BinnerF32x3<128, 32, 32>;

/// One palette for every frame, from an even sample of their pixels: Wu's method gives a first
/// guess, k-means refines it (both by `quantette`, in Oklab).
fn gif_palette(frames: &Frames) -> Result<PaletteBuf<Oklab>, RenderError> {
    let total: usize = frames.images.iter().map(|i| i.len() / 4).sum();
    let stride = (total / PALETTE_SAMPLE_PIXELS).max(1);
    let mut sample: Vec<Srgb<u8>> = frames
        .images
        .iter()
        .flat_map(|image| image.chunks_exact(4))
        .step_by(stride)
        .map(|p| Srgb::new(p[0], p[1], p[2]))
        .collect();
    if sample.is_empty() {
        sample.push(Srgb::new(0, 0, 0));
    }
    let colours = srgb8_to_oklab_par(&sample);
    let too_many = |e: quantette::LengthOutOfRange| RenderError::Encode {
        path: PathBuf::from("(the GIF's palette)"),
        reason: e.to_string(),
    };
    let binner = PaletteBinner::new(PaletteBinner::OKLAB_COMPONENT_RANGES_FROM_SRGB8);
    let first_guess = WuF32x3::run_slice_par(&colours, binner)
        .map_err(too_many)?
        .palette(PaletteSize::MAX);
    Ok(Kmeans::run_slice_par(&colours, first_guess, KmeansOptions::new())
        .map_err(too_many)?
        .into_palette())
}

/// The RGB of RGBA pixels.
fn rgb_pixels(rgba: &[u8]) -> Vec<Srgb<u8>> {
    rgba.chunks_exact(4).map(|p| Srgb::new(p[0], p[1], p[2])).collect()
}

/// Writes the frames as `frame-00000.png`, ... into `dir` (created if missing); returns the files.
pub fn write_pngs(frames: &Frames, dir: &Path) -> Result<Vec<PathBuf>, RenderError> {
    fs::create_dir_all(dir).map_err(|source| RenderError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut written = Vec::new();
    for (i, image) in frames.images.iter().enumerate() {
        let path = dir.join(format!("frame-{i:05}.png"));
        write_png(&path, frames.width, frames.height, image)?;
        written.push(path);
    }
    Ok(written)
}

/// Writes one RGBA image as a PNG.
fn write_png(path: &Path, width: u32, height: u32, rgba: &[u8]) -> Result<(), RenderError> {
    let (file, encode) = (create(path)?, encode_error(path));
    let mut encoder = png::Encoder::new(file, width, height);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| encode(e.to_string()))?;
    writer.write_image_data(rgba).map_err(|e| encode(e.to_string()))?;
    writer.finish().map_err(|e| encode(e.to_string()))
}

/// Creates an output file, buffered.
fn create(path: &Path) -> Result<std::io::BufWriter<fs::File>, RenderError> {
    fs::File::create(path)
        .map(std::io::BufWriter::new)
        .map_err(|source| RenderError::Write {
            path: path.to_path_buf(),
            source,
        })
}

/// The error for an encoder failing on `path`.
fn encode_error(path: &Path) -> impl Fn(String) -> RenderError + '_ {
    move |reason| RenderError::Encode {
        path: path.to_path_buf(),
        reason,
    }
}
