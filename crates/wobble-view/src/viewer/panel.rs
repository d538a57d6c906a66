//! The egui panels: controls on the left (scene, run controls, architecture, substeps, and per
//! body topology, K, radius, stiffness and damping), statistics on the right, at the window's
//! edges (egui draws with a camera of its own over the whole window). The 3D camera's viewport
//! is the space between them.

use std::time::Instant;

use bevy::camera::Viewport;
use bevy::prelude::*;
use bevy::window::PrimaryWindow;
use bevy_egui::{EguiContexts, egui};
use wobble_engine::architectures::Arch;
use wobble_engine::diagnostics::Stage;
use wobble_engine::scene::{BUILTIN_SCENES, MAX_K};

use super::camera::OrbitCamera;
use super::controls::{SPEED_RANGE, ViewerCommand};
use super::session::{TopologyChoice, ViewerSession, has_triangles, shape_spacing};
use super::stats::{RenderRate, SimulationStats, stage_colour};
use crate::plugin::{WobbleControls, WobbleDisplay, WobbleSimulation};

/// Seconds of history the stage graph shows.
const GRAPH_FRAMES: usize = 300;

/// Values being edited in the panel, applied when a drag ends or a choice is made (so dragging a
/// slider across a large scene does not rebuild it every frame).
#[derive(Resource, Default, Debug)]
pub struct PanelEdits {
    substeps: u32,
    bodies: Vec<BodyEdit>,
    /// The session generation these buffers were filled from.
    filled_from: Option<u64>,
}

#[derive(Clone, Debug, PartialEq)]
struct BodyEdit {
    stiffness: f32,
    damping: f32,
    topology: Option<TopologyChoice>,
    k: u32,
    radius: f32,
}

impl PanelEdits {
    fn refill(&mut self, session: &ViewerSession) {
        if self.filled_from == Some(session.generation) {
            return;
        }
        self.substeps = session.file.substeps.clamp(1, 100_000) as u32;
        self.bodies = session
            .file
            .bodies
            .iter()
            .map(|b| {
                let chosen = b.springs.as_ref().and_then(TopologyChoice::of);
                let spacing = shape_spacing(&b.shape).unwrap_or(0.05);
                BodyEdit {
                    stiffness: b.stiffness,
                    damping: b.damping,
                    topology: chosen.map(|c| c.0),
                    k: chosen.and_then(|c| c.1).unwrap_or(12),
                    // Far enough to reach a lattice's diagonal neighbours.
                    radius: chosen.and_then(|c| c.2).unwrap_or(spacing * 1.8),
                }
            })
            .collect();
        self.filled_from = Some(session.generation);
    }
}

/// Whether a widget's edit is finished: a click or typed value, or the end of a drag.
fn committed(response: &egui::Response) -> bool {
    response.drag_stopped() || (response.changed() && !response.dragged())
}

/// Draws both panels and sends what the user asks for as [`ViewerCommand`]s; fits the camera's
/// viewport between the panels.
#[allow(clippy::too_many_arguments)]
pub fn draw_panels(
    mut contexts: EguiContexts,
    session: Res<ViewerSession>,
    controls: Res<WobbleControls>,
    display: Res<WobbleDisplay>,
    time: Res<Time<Virtual>>,
    simulation: Option<Res<WobbleSimulation>>,
    rate: Res<RenderRate>,
    mut edits: ResMut<PanelEdits>,
    mut commands: MessageWriter<ViewerCommand>,
    window: Query<&Window, With<PrimaryWindow>>,
    mut cameras: Query<&mut Camera, With<OrbitCamera>>,
) -> Result {
    let ctx = contexts.ctx_mut()?.clone();
    edits.refill(&session);
    let mut root = egui::Ui::new(
        ctx.clone(),
        "wobble-viewer".into(),
        egui::UiBuilder::new()
            .layer_id(egui::LayerId::background())
            .max_rect(ctx.viewport_rect()),
    );
    let left = egui::Panel::left("controls")
        .resizable(true)
        .default_size(290.0)
        .show(&mut root, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                controls_panel(ui, &session, &controls, &time, &mut edits, &mut commands);
                ui.separator();
                let mut wanted = *display;
                ui.horizontal(|ui| {
                    ui.label("draw");
                    ui.checkbox(&mut wanted.skins, "skins");
                    ui.checkbox(&mut wanted.points, "points");
                    ui.checkbox(&mut wanted.springs, "springs");
                });
                if wanted != *display {
                    commands.write(ViewerCommand::SetDisplay(wanted));
                }
            });
        })
        .response
        .rect
        .width();
    let right = egui::Panel::right("stats")
        .resizable(true)
        .default_size(270.0)
        .show(&mut root, |ui| {
            stats_panel(ui, simulation.as_deref(), &rate);
        })
        .response
        .rect
        .width();

    if let (Ok(window), Ok(mut camera)) = (window.single(), cameras.single_mut()) {
        let scale = window.scale_factor();
        let (width, height) = (window.physical_width(), window.physical_height());
        let x = ((left * scale) as u32).min(width.saturating_sub(1));
        let w = width.saturating_sub(x + (right * scale) as u32).max(1);
        let viewport = Viewport {
            physical_position: UVec2::new(x, 0),
            physical_size: UVec2::new(w, height.max(1)),
            ..default()
        };
        let same = camera.viewport.as_ref().is_some_and(|v| {
            v.physical_position == viewport.physical_position && v.physical_size == viewport.physical_size
        });
        if !same {
            camera.viewport = Some(viewport);
        }
    }
    Ok(())
}

fn controls_panel(
    ui: &mut egui::Ui,
    session: &ViewerSession,
    controls: &WobbleControls,
    time: &Time<Virtual>,
    edits: &mut PanelEdits,
    commands: &mut MessageWriter<ViewerCommand>,
) {
    ui.heading("Wobble");
    let current = session.name();
    egui::ComboBox::from_label("scene")
        .selected_text(current.as_str())
        .show_ui(ui, |ui| {
            for scene in BUILTIN_SCENES {
                if ui
                    .selectable_label(current == scene.name, scene.name)
                    .on_hover_text(scene.summary)
                    .clicked()
                    && current != scene.name
                {
                    commands.write(ViewerCommand::LoadScene(scene.name.to_string()));
                }
            }
        });
    ui.horizontal(|ui| {
        let label = if controls.paused { "▶ Run" } else { "⏸ Pause" };
        if ui.button(label).on_hover_text("Space").clicked() {
            commands.write(ViewerCommand::TogglePause);
        }
        if ui.button("Step").on_hover_text("N: one frame, then pause").clicked() {
            commands.write(ViewerCommand::Step);
        }
        if ui
            .button("Reset")
            .on_hover_text("R: start again, keeping the settings")
            .clicked()
        {
            commands.write(ViewerCommand::Reset);
        }
        if ui
            .button("Frame")
            .on_hover_text("F: camera back to the start")
            .clicked()
        {
            commands.write(ViewerCommand::FrameCamera);
        }
    });
    let mut speed = time.relative_speed();
    let response = ui.add(
        egui::Slider::new(&mut speed, SPEED_RANGE.0..=SPEED_RANGE.1)
            .logarithmic(true)
            .text("speed (M: slow motion)"),
    );
    if response.changed() {
        commands.write(ViewerCommand::SetSpeed(speed));
    }

    ui.separator();
    let mut arch = session.arch;
    egui::ComboBox::from_label("architecture")
        .selected_text(arch.name())
        .show_ui(ui, |ui| {
            for a in Arch::ALL {
                let runs_here = a != Arch::Oop;
                let option = ui.add_enabled(runs_here, egui::Button::selectable(arch == a, a.name()));
                let option = if runs_here {
                    option
                } else {
                    option.on_disabled_hover_text("its objects share Rc pointers and cannot leave their thread")
                };
                if option.clicked() {
                    arch = a;
                }
            }
        });
    if arch != session.arch {
        commands.write(ViewerCommand::SetArch(arch));
    }
    let response = ui.add(
        egui::DragValue::new(&mut edits.substeps)
            .range(1..=100_000)
            .update_while_editing(false)
            .prefix("substeps "),
    );
    if committed(&response) {
        commands.write(ViewerCommand::SetSubsteps(edits.substeps));
    }

    for (b, body) in session.file.bodies.iter().enumerate() {
        let Some(edit) = edits.bodies.get_mut(b) else {
            continue;
        };
        let name = body.name.clone().unwrap_or_else(|| format!("body{b}"));
        egui::CollapsingHeader::new(format!("body \"{name}\""))
            .default_open(b == 0)
            .show(ui, |ui| body_controls(ui, b, &body.shape, edit, commands));
    }

    if let Some(refusal) = &session.refusal {
        ui.separator();
        ui.colored_label(egui::Color32::from_rgb(200, 40, 40), format!("Not applied: {refusal}"));
    }
    for warning in &session.warnings {
        ui.colored_label(egui::Color32::from_rgb(180, 120, 0), warning);
    }
    ui.separator();
    ui.label("Drag a point to pull it; drag elsewhere to turn, shift-drag to pan, scroll to zoom.");
}

fn body_controls(
    ui: &mut egui::Ui,
    b: usize,
    shape: &wobble_engine::scene::format::ShapeDesc,
    edit: &mut BodyEdit,
    commands: &mut MessageWriter<ViewerCommand>,
) {
    let mut springs_changed = false;
    let mut topology = edit.topology;
    egui::ComboBox::from_id_salt(("topology", b))
        .selected_text(topology.map_or("as the shape builds them", |t| t.label()))
        .show_ui(ui, |ui| {
            for choice in TopologyChoice::ALL {
                if choice.needs_triangles() && !has_triangles(shape) {
                    continue;
                }
                ui.selectable_value(&mut topology, Some(choice), choice.label());
            }
        });
    if topology != edit.topology {
        edit.topology = topology;
        springs_changed = true;
    }
    if let Some(choice) = edit.topology {
        if choice.uses_k() {
            let r = ui.add(egui::Slider::new(&mut edit.k, 1..=MAX_K as u32).text("K"));
            springs_changed |= committed(&r);
        }
        if choice.uses_radius() {
            springs_changed |= log_slider(ui, &mut edit.radius, 0.005..=1.0, "radius, m");
        }
        if springs_changed {
            commands.write(ViewerCommand::SetSprings {
                body: b,
                springs: choice.springs(edit.k, edit.radius),
            });
        }
    }
    if log_slider(ui, &mut edit.stiffness, 1.0..=1e6, "stiffness, N/m") {
        commands.write(ViewerCommand::SetStiffness {
            body: b,
            stiffness: edit.stiffness,
        });
    }
    if log_slider(ui, &mut edit.damping, 0.0..=100.0, "damping, N·s/m") {
        commands.write(ViewerCommand::SetDamping {
            body: b,
            damping: edit.damping,
        });
    }
}

/// A logarithmic slider; true when its edit is finished (see [`committed`]).
fn log_slider(ui: &mut egui::Ui, value: &mut f32, range: std::ops::RangeInclusive<f32>, text: &str) -> bool {
    committed(&ui.add(egui::Slider::new(value, range).logarithmic(true).text(text)))
}

fn stats_panel(ui: &mut egui::Ui, simulation: Option<&WobbleSimulation>, rate: &RenderRate) {
    ui.heading("Statistics");
    let Some(simulation) = simulation else {
        ui.label("no simulation running");
        return;
    };
    let stats = SimulationStats::of(simulation, Instant::now());
    egui::Grid::new("numbers").num_columns(2).show(ui, |ui| {
        let mut row = |name: &str, value: String| {
            ui.label(name);
            ui.label(value);
            ui.end_row();
        };
        row("drawn", format!("{:.0} frames/s", rate.fps));
        row("simulated", format!("{:.0} frames/s", stats.frames_per_second));
        row("time", format!("{:.2} s", stats.time));
        row("points", simulation.with(|s| s.point_count()).to_string());
        row("springs", stats.springs.to_string());
        row("contacts", stats.contacts.to_string());
        for stage in Stage::ALL {
            row(stage.name(), format!("{:.3} ms", stats.stage_ms[stage as usize]));
        }
        row("total", format!("{:.3} ms", stats.stage_ms.iter().sum::<f32>()));
    });
    if let Some(error) = &simulation.error {
        ui.colored_label(egui::Color32::from_rgb(200, 40, 40), format!("Stopped: {error}"));
    }
    ui.separator();
    ui.label("ms per frame by stage, last frames");
    stage_graph(ui, simulation);
}

/// Lines of each stage's time per frame over the last [`GRAPH_FRAMES`] frames.
fn stage_graph(ui: &mut egui::Ui, simulation: &WobbleSimulation) {
    let width = ui.available_width().max(100.0);
    let (rect, _) = ui.allocate_exact_size(egui::vec2(width, 120.0), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, egui::Color32::from_gray(30));
    let frames: Vec<_> = simulation.history.iter().rev().take(GRAPH_FRAMES).collect();
    let peak = frames
        .iter()
        .map(|(_, r)| r.timings.total().as_secs_f32() * 1e3)
        .fold(0.0f32, f32::max)
        .max(0.01);
    let x_of = |i: usize| rect.right() - rect.width() * i as f32 / (GRAPH_FRAMES - 1) as f32;
    let y_of = |ms: f32| rect.bottom() - rect.height() * (ms / peak).min(1.0);
    for stage in Stage::ALL {
        let [r, g, b] = stage_colour(stage);
        let points: Vec<egui::Pos2> = frames
            .iter()
            .enumerate()
            .map(|(i, (_, report))| egui::pos2(x_of(i), y_of(report.timings.get(stage).as_secs_f32() * 1e3)))
            .collect();
        if points.len() > 1 {
            painter.add(egui::Shape::line(
                points,
                egui::Stroke::new(1.5, egui::Color32::from_rgb(r, g, b)),
            ));
        }
    }
    painter.text(
        rect.left_top() + egui::vec2(4.0, 2.0),
        egui::Align2::LEFT_TOP,
        format!("{peak:.2} ms"),
        egui::FontId::monospace(11.0),
        egui::Color32::from_gray(200),
    );
    ui.horizontal_wrapped(|ui| {
        for stage in Stage::ALL {
            let [r, g, b] = stage_colour(stage);
            ui.colored_label(egui::Color32::from_rgb(r, g, b), stage.name());
        }
    });
}
