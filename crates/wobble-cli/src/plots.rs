//! Plots of a benchmark sweep in the dissertation's style, as SVG and PNG: frames per second
//! against springs per point (one line per architecture, size and thread count, like its
//! Figures 5-1 and 5-3), and a stacked bar of the time per stage (like its Entity Debugger).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use wobble_engine::architectures::Arch;
use wobble_engine::diagnostics::Stage;

use crate::CliError;
use crate::measure::Measurement;

const FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
const SIZE: (u32, u32) = (1500, 900);

fn colour(arch: Arch) -> RGBColor {
    match arch {
        Arch::Oop => RGBColor(214, 96, 77),
        Arch::OopMaster => RGBColor(244, 165, 130),
        Arch::Ecs => RGBColor(67, 147, 195),
        Arch::Soa => RGBColor(33, 102, 172),
    }
}

fn stage_colour(stage: Stage) -> RGBColor {
    match stage {
        Stage::Topology => RGBColor(27, 158, 119),
        Stage::Forces => RGBColor(217, 95, 2),
        Stage::Collisions => RGBColor(117, 112, 179),
        Stage::Integration => RGBColor(231, 41, 138),
    }
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Writes both plots as SVG and PNG into `dir`; returns the files written.
pub fn write_plots(measurements: &[Measurement], dir: &Path, experiment: &str) -> Result<Vec<PathBuf>, CliError> {
    // Registering twice (a second sweep in one process) is harmless.
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    let mut written = Vec::new();
    let svg = |stem: &str| dir.join(format!("{stem}.svg"));
    let png = |stem: &str| dir.join(format!("{stem}.png"));
    for path in [
        svg("fps_vs_springs"),
        png("fps_vs_springs"),
        svg("stage_time"),
        png("stage_time"),
    ] {
        let stages = path.file_stem().is_some_and(|s| s == "stage_time");
        let result = if path.extension().is_some_and(|e| e == "svg") {
            let area = SVGBackend::new(&path, SIZE).into_drawing_area();
            if stages {
                draw_stages(measurements, experiment, area)
            } else {
                draw_fps(measurements, experiment, area)
            }
        } else {
            let area = BitMapBackend::new(&path, SIZE).into_drawing_area();
            if stages {
                draw_stages(measurements, experiment, area)
            } else {
                draw_fps(measurements, experiment, area)
            }
        };
        result.map_err(|e| plot_error(&path, e))?;
        written.push(path);
    }
    Ok(written)
}

fn plot_error(path: &Path, e: Box<dyn std::error::Error>) -> CliError {
    CliError::Output {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    }
}

/// Frames per second against springs per point (K): one panel per size, one line per architecture
/// and thread count (solid one thread, dashed all threads), and a legend in a panel of its own.
fn draw_fps<DB: DrawingBackend>(
    measurements: &[Measurement],
    experiment: &str,
    root: DrawingArea<DB, Shift>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!("{experiment}: frames per second against springs per point"),
        ("sans-serif", 26),
    )?;
    let mut sizes: Vec<usize> = measurements.iter().map(|m| m.points).collect();
    sizes.sort_unstable();
    sizes.dedup();
    let mut series: Vec<(Arch, u64)> = measurements.iter().map(|m| (m.point.arch, m.point.threads)).collect();
    series.sort_by_key(|&(a, t)| (Arch::ALL.iter().position(|&b| b == a), t));
    series.dedup();
    // One panel per size plus one for the legend, three to a row.
    let columns = (sizes.len() + 1).min(3);
    let rows = (sizes.len() + 1).div_ceil(columns);
    let panels = root.split_evenly((rows, columns));
    let max_k = measurements.iter().map(|m| m.point.k).max().unwrap_or(48) as f64;
    for (panel, &points) in panels.iter().zip(&sizes) {
        let of_size: Vec<&Measurement> = measurements
            .iter()
            .filter(|m| m.points == points && m.fps.is_finite())
            .collect();
        let lowest = of_size.iter().map(|m| m.fps).fold(f64::INFINITY, f64::min);
        let highest = of_size.iter().map(|m| m.fps).fold(0.0, f64::max);
        let (lowest, highest) = if lowest.is_finite() && highest > 0.0 {
            (lowest / 1.4, highest * 1.4)
        } else {
            (1.0, 10.0)
        };
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("{points} points"), ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..max_k + 4.0, (lowest..highest).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("K (springs each point picks)")
            .y_desc("frames per second (log)")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .light_line_style(WHITE)
            .draw()?;
        for &(arch, threads) in &series {
            let mut line: Vec<(f64, f64)> = of_size
                .iter()
                .filter(|m| m.point.arch == arch && m.point.threads == threads)
                .map(|m| (m.point.k as f64, m.fps))
                .collect();
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
            let style = series_style(arch, threads);
            if threads > 1 {
                chart.draw_series(DashedLineSeries::new(line.clone(), 8, 5, style))?;
            } else {
                chart.draw_series(LineSeries::new(line.clone(), style))?;
            }
            chart.draw_series(line.iter().map(|&(x, y)| {
                let marker = if threads > 1 { style.filled() } else { style };
                Circle::new((x, y), 4, marker)
            }))?;
        }
    }
    if let Some(legend) = panels.get(sizes.len()) {
        draw_legend(legend, &series)?;
    }
    root.present()?;
    Ok(())
}

/// The legend of [`draw_fps`]: a line, a marker and a label for each architecture and thread count.
fn draw_legend<DB: DrawingBackend>(legend: &DrawingArea<DB, Shift>, series: &[(Arch, u64)]) -> DrawResult
where
    DB::ErrorType: 'static,
{
    for (row, &(arch, threads)) in series.iter().enumerate() {
        let y = 40 + 30 * row as i32;
        let style = series_style(arch, threads);
        let marker = if threads > 1 { style.filled() } else { style };
        legend.draw(&PathElement::new(vec![(30, y), (80, y)], style))?;
        legend.draw(&Circle::new((55, y), 4, marker))?;
        let label = format!(
            "{arch}, {threads} thread{}",
            if threads > 1 { "s (dashed)" } else { "" }
        );
        legend.draw(&Text::new(label, (95, y - 9), ("sans-serif", 18)))?;
    }
    Ok(())
}

fn series_style(arch: Arch, threads: u64) -> ShapeStyle {
    ShapeStyle {
        color: colour(arch).to_rgba(),
        filled: false,
        stroke_width: if threads > 1 { 2 } else { 3 },
    }
}

/// Time per stage for the largest size and K, one stacked bar per architecture and threads.
fn draw_stages<DB: DrawingBackend>(
    measurements: &[Measurement],
    experiment: &str,
    root: DrawingArea<DB, Shift>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let points = measurements.iter().map(|m| m.points).max().unwrap_or(0);
    let k = measurements
        .iter()
        .filter(|m| m.points == points)
        .map(|m| m.point.k)
        .max()
        .unwrap_or(0);
    let bars: Vec<&Measurement> = measurements
        .iter()
        .filter(|m| m.points == points && m.point.k == k)
        .collect();
    let top = bars.iter().map(|m| m.stage_ms.iter().sum::<f64>()).fold(0.1, f64::max) * 1.15;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("{experiment}: time per stage, {points} points, K = {k}"),
            ("sans-serif", 24),
        )
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.5..bars.len() as f64 - 0.5, 0.0..top)?;
    let labels: Vec<String> = bars
        .iter()
        .map(|m| format!("{} {}t", m.point.arch, m.point.threads))
        .collect();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(bars.len().max(1))
        // Ticks fall on whole numbers: the bars' centres.
        .x_label_formatter(&|x| {
            if (x - x.round()).abs() < 1e-6 && *x >= 0.0 {
                labels.get(x.round() as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_desc("ms per frame (median)")
        .draw()?;
    for (s, stage) in Stage::ALL.iter().enumerate() {
        let rects = bars.iter().enumerate().map(|(i, m)| {
            let below: f64 = m.stage_ms[..s].iter().sum();
            let x = i as f64;
            Rectangle::new(
                [(x - 0.35, below), (x + 0.35, below + m.stage_ms[s])],
                stage_colour(*stage).filled(),
            )
        });
        chart
            .draw_series(rects)?
            .label(stage.name())
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], stage_colour(*stage).filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    root.present()?;
    Ok(())
}
