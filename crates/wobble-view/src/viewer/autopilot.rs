//! The autopilot: drives the viewer through every control on every scene it is given, the way a
//! user would (a grab with the pointer, a camera drag and scroll through Bevy's own mouse input,
//! and the same commands the panel sends), checks that each did what it should, and exits. The
//! viewer's test runs it under Xvfb; `wobble view --autopilot` runs it anywhere with a display.
//!
//! The checks run one after another on each scene, in the order of `CHECKS`; each is a function
//! called once a frame until it passes or fails.

use std::sync::{Arc, Mutex};
use std::time::Instant;

use bevy::input::ButtonState;
use bevy::input::mouse::{MouseButtonInput, MouseMotion, MouseScrollUnit, MouseWheel};
use bevy::input::touch::TouchPhase;
use bevy::prelude::*;
use bevy::window::PrimaryWindow;
use wobble_engine::architectures::Arch;
use wobble_engine::model::SceneModel;
use wobble_engine::scene::format::{SceneFile, SpringsDesc};
use wobble_engine::topology::Topology;

use super::camera::OrbitCamera;
use super::controls::ViewerCommand;
use super::grab::{Grab, Pointer, pick_point};
use super::session::ViewerSession;
use crate::plugin::{PointSphere, SpringLinesDrawn, WobbleControls, WobbleDisplay, WobbleScene, WobbleSimulation};

/// Frames any one check may take before the autopilot gives up.
const CHECK_TIMEOUT_FRAMES: u32 = 900;
/// The grab's drag: the pointer moves this many pixels up over this much simulated time, then
/// holds still while the point catches up. Timed in simulated seconds, not drawn frames, so the
/// scene does the same whatever the frame rate (in `pusher` the plate starts at 0.5 s and would
/// sweep into a point held at its height).
const DRAG_PIXELS: f32 = 120.0;
const DRAG_SECONDS: f64 = 0.2;
const SETTLE_SECONDS: f64 = 0.1;

/// One check: its name, and the function that drives it for one frame and says how it stands.
struct Check {
    /// What the check is about; a check that times out is reported by it.
    name: &'static str,
    /// Runs the check for one frame.
    run: fn(&mut World, &mut Now) -> Progress,
}

/// The check `name`, driven by `run`.
const fn check(name: &'static str, run: fn(&mut World, &mut Now) -> Progress) -> Check {
    Check { name, run }
}

/// The checks, in the order they run on every scene.
const CHECKS: &[Check] = &[
    check("the scene loads", scene_loads),
    check("pressing on a point grabs it", grab_press),
    check("the grabbed point follows a drag", grab_drag),
    check("releasing lets go", grab_release),
    check("the camera turns and zooms", camera_turn_and_zoom),
    check("pause", pause),
    check("step one frame", step_one_frame),
    check("slow motion", slow_motion),
    check("stiffness, live", stiffness),
    check("damping, live", damping),
    check("substeps, live", substeps),
    check("topology: 8 nearest neighbours", nearest_8),
    check("topology: 5 nearest neighbours", nearest_5),
    check("every architecture", architectures),
    check("reset", reset),
    check("point spheres and spring lines", display),
    check("frame the camera", frame_camera),
];

/// What the autopilot found: one line per check passed, and the failure if there was one.
#[derive(Clone, Debug, Default)]
pub struct AutopilotReport {
    /// What was checked, in order.
    pub passed: Vec<String>,
    /// The check that failed, if any.
    pub failure: Option<String>,
    /// Every scene was checked to the end.
    pub finished: bool,
}

/// The autopilot's progress.
#[derive(Resource)]
pub struct Autopilot {
    scenes: Vec<String>,
    scene: usize,
    /// The check under way: an index into [`CHECKS`].
    check: usize,
    /// Frames spent in the current check.
    frames: u32,
    memo: Memo,
    report: Arc<Mutex<AutopilotReport>>,
}

/// Values recorded when a check starts, to compare with when it ends.
#[derive(Default, Clone)]
struct Memo {
    frame: u64,
    time: f64,
    real: Option<Instant>,
    held: Option<(usize, usize, Vec3)>,
    orbit: Option<OrbitCamera>,
    value: f32,
}

impl Autopilot {
    /// Visits `scenes` in order (the first is the one the viewer opens with); the report is
    /// shared so it outlives the app.
    pub fn new(scenes: Vec<String>, report: Arc<Mutex<AutopilotReport>>) -> Self {
        Self {
            scenes,
            scene: 0,
            check: 0,
            frames: 0,
            memo: Memo::default(),
            report,
        }
    }
}

/// What a check says after a frame.
enum Progress {
    /// Not done yet.
    Wait,
    /// Done, with what was checked.
    Passed(String),
    /// Done: go to the next check without a line in the report.
    Next,
    /// A check failed.
    Failed(String),
}

/// What a check sees in the frame it runs in.
struct Now<'a> {
    /// Frames the check has already run.
    frames: u32,
    /// The simulation's frame and simulated time.
    frame: u64,
    time: f64,
    /// The model running now.
    model: SceneModel,
    /// The viewer's session: the description running, its architecture, the last refusal.
    session: ViewerSession,
    /// The scene the autopilot is checking.
    scene: &'a str,
    /// What the check recorded in its earlier frames.
    memo: &'a mut Memo,
}

/// Runs one frame of the autopilot.
pub fn run_autopilot(world: &mut World) {
    let Some(mut pilot) = world.remove_resource::<Autopilot>() else {
        return;
    };
    let progress = if pilot.frames > CHECK_TIMEOUT_FRAMES {
        Progress::Failed(format!(
            "check {} ({}) did not finish in {CHECK_TIMEOUT_FRAMES} frames",
            pilot.check, CHECKS[pilot.check].name
        ))
    } else {
        run_check(world, &mut pilot)
    };
    pilot.frames += 1;
    let scene = pilot.scenes[pilot.scene].clone();
    let mut finished = false;
    match progress {
        Progress::Wait => {}
        Progress::Next | Progress::Passed(_) => {
            if let Progress::Passed(line) = progress {
                let line = format!("{scene}: {line}");
                println!("autopilot: {line}");
                pilot.report.lock().unwrap_or_else(|e| e.into_inner()).passed.push(line);
            }
            pilot.check += 1;
            pilot.frames = 0;
            if pilot.check == CHECKS.len() {
                pilot.check = 0;
                pilot.scene += 1;
                if let Some(next) = pilot.scenes.get(pilot.scene) {
                    world.write_message(ViewerCommand::LoadScene(next.clone()));
                } else {
                    finished = true;
                    pilot.report.lock().unwrap_or_else(|e| e.into_inner()).finished = true;
                    world.write_message(AppExit::Success);
                }
            }
        }
        Progress::Failed(why) => {
            let why = format!("{scene}: {why}");
            eprintln!("autopilot: FAILED: {why}");
            pilot.report.lock().unwrap_or_else(|e| e.into_inner()).failure = Some(why);
            finished = true;
            world.write_message(AppExit::error());
        }
    }
    if !finished {
        world.insert_resource(pilot);
    }
}

/// Runs the current check for one frame, once the simulation and its model are there.
fn run_check(world: &mut World, pilot: &mut Autopilot) -> Progress {
    let Some((frame, time)) = sim_clock(world) else {
        return Progress::Wait;
    };
    let Some(model) = model_of(world).cloned() else {
        return Progress::Wait;
    };
    let session = world.resource::<ViewerSession>().clone();
    let mut now = Now {
        frames: pilot.frames,
        frame,
        time,
        model,
        session,
        scene: &pilot.scenes[pilot.scene],
        memo: &mut pilot.memo,
    };
    (CHECKS[pilot.check].run)(world, &mut now)
}

fn sim_clock(world: &World) -> Option<(u64, f64)> {
    world
        .get_resource::<WobbleSimulation>()
        .map(|s| s.with(|sim| (sim.state().frame, sim.time())))
}

fn model_of(world: &World) -> Option<&SceneModel> {
    world.get_resource::<WobbleScene>().map(|s| &s.model)
}

fn point_of(world: &World, body: usize, point: usize) -> Option<Vec3> {
    let sim = world.get_resource::<WobbleSimulation>()?;
    let state = sim.state();
    state
        .bodies
        .get(body)?
        .positions
        .get(point)
        .map(|p| Vec3::from_array(*p))
}

fn camera(world: &mut World) -> Option<(Camera, GlobalTransform)> {
    let mut q = world.query_filtered::<(&Camera, &GlobalTransform), With<OrbitCamera>>();
    q.single(world).ok().map(|(c, t)| (c.clone(), *t))
}

fn orbit(world: &mut World) -> Option<OrbitCamera> {
    let mut q = world.query::<&OrbitCamera>();
    q.single(world).ok().copied()
}

fn window(world: &mut World) -> Option<Entity> {
    let mut q = world.query_filtered::<Entity, With<PrimaryWindow>>();
    q.single(world).ok()
}

/// The cursor position that picks an unpinned point of the first body, and that point: as near
/// the top centre of the body's image as can be, so that dragging it up lifts it clear of the
/// scene's boxes (a moving plate would otherwise push it away from the cursor, as it should).
fn grab_spot(world: &mut World) -> Option<(Vec2, usize, usize, Vec3)> {
    let (camera, transform) = camera(world)?;
    let model = model_of(world)?.clone();
    let state = world.get_resource::<WobbleSimulation>()?.state();
    let on_screen: Vec<Vec2> = state
        .bodies
        .first()?
        .positions
        .iter()
        .filter_map(|&p| camera.world_to_viewport(&transform, Vec3::from_array(p)).ok())
        .collect();
    let centre_x = on_screen.iter().map(|s| s.x).sum::<f32>() / on_screen.len().max(1) as f32;
    let top = on_screen.iter().map(|s| s.y).fold(f32::INFINITY, f32::min);
    // The top of the body, or for a body that hangs from pins, the point farthest from them
    // (one next to a pin cannot follow a long drag).
    let aim = farthest_from_pins(&model, &state.bodies.first()?.positions)
        .and_then(|p| camera.world_to_viewport(&transform, p).ok())
        .unwrap_or(Vec2::new(centre_x, top));
    let mut candidates: Vec<(f32, Vec2)> = on_screen.iter().map(|&s| (s.distance(aim), s)).collect();
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
    candidates.iter().take(200).find_map(|&(_, cursor)| {
        let (b, i, p) = pick_point(&camera, &transform, cursor, &model, &state)?;
        let pinned = model.bodies.get(b).and_then(|body| body.pinned.get(i)).copied()?;
        (!pinned).then_some((cursor, b, i, p))
    })
}

/// Where the first body's point farthest from its nearest pinned point is, if it has pins.
fn farthest_from_pins(model: &SceneModel, positions: &[[f32; 3]]) -> Option<Vec3> {
    let pinned = &model.bodies.first()?.pinned;
    let pins: Vec<Vec3> = positions
        .iter()
        .zip(pinned)
        .filter(|(_, pinned)| **pinned)
        .map(|(p, _)| Vec3::from_array(*p))
        .collect();
    let nearest_pin = |p: Vec3| pins.iter().map(|q| q.distance(p)).fold(f32::INFINITY, f32::min);
    positions
        .iter()
        .map(|p| Vec3::from_array(*p))
        .filter(|_| !pins.is_empty())
        .max_by(|a, b| nearest_pin(*a).total_cmp(&nearest_pin(*b)))
}

/// Optional point spheres (those over skins) shown, and all of them.
fn optional_spheres(world: &mut World) -> (usize, usize) {
    let mut q = world.query::<(&PointSphere, &Visibility)>();
    let optional: Vec<bool> = q
        .iter(world)
        .filter(|(p, _)| p.optional)
        .map(|(_, v)| *v != Visibility::Hidden)
        .collect();
    (optional.iter().filter(|&&shown| shown).count(), optional.len())
}

fn set_pointer(world: &mut World, position: Option<Vec2>, pressed: bool, just_pressed: bool) {
    *world.resource_mut::<Pointer>() = Pointer {
        position,
        pressed,
        just_pressed,
        scripted: true,
    };
}

/// The scene has loaded and drawn a few frames; it is let run.
fn scene_loads(world: &mut World, now: &mut Now) -> Progress {
    if now.session.name() != now.scene {
        return Progress::Wait;
    }
    if now.frames < 5 {
        return Progress::Wait;
    }
    world.resource_mut::<WobbleControls>().paused = false;
    Progress::Passed(format!("loaded, {} points", now.model.point_count()))
}

/// Presses on a point: the grab holds that point.
fn grab_press(world: &mut World, now: &mut Now) -> Progress {
    let memo = &mut *now.memo;
    if now.frames == 0 {
        let Some((cursor, b, i, p)) = grab_spot(world) else {
            return Progress::Failed("no unpinned point of the first body is on screen".into());
        };
        memo.held = Some((b, i, p));
        memo.value = cursor.y;
        set_pointer(world, Some(cursor), true, true);
        return Progress::Wait;
    }
    let pointer = *world.resource::<Pointer>();
    set_pointer(world, pointer.position, true, false);
    match world.resource::<Grab>().held() {
        Some(h) if Some((h.body, h.point)) == memo.held.map(|(b, i, _)| (b, i)) => Progress::Next,
        Some(h) => Progress::Failed(format!("grabbed point {} instead of {:?}", h.point, memo.held)),
        None => Progress::Failed("pressing on a point did not grab it".into()),
    }
}

/// Drags the held point up the screen: it follows the pointer.
fn grab_drag(world: &mut World, now: &mut Now) -> Progress {
    let (time, memo) = (now.time, &mut *now.memo);
    let Some((b, i, start)) = memo.held else {
        return Progress::Failed("nothing held".into());
    };
    if now.frames == 0 {
        memo.time = time;
    }
    let dragged = time - memo.time;
    if dragged < DRAG_SECONDS + SETTLE_SECONDS {
        let up = DRAG_PIXELS * (dragged / DRAG_SECONDS).min(1.0) as f32;
        let pointer = *world.resource::<Pointer>();
        let position = pointer.position.map(|p| Vec2::new(p.x, memo.value - up));
        set_pointer(world, position, true, false);
        return Progress::Wait;
    }
    let Some(target) = world.resource::<Grab>().held().map(|h| h.target) else {
        return Progress::Failed("the grab let go while dragging".into());
    };
    let Some(point) = point_of(world, b, i) else {
        return Progress::Failed("the held point is gone".into());
    };
    let drag = target - start;
    if drag.length() < 1e-3 {
        return Progress::Failed("dragging did not move the grab's target".into());
    }
    // How far along the drag the point came (a moving box may also push it sideways).
    let followed = (point - start).dot(drag) / drag.length_squared();
    if followed < 0.5 {
        return Progress::Failed(format!(
            "the held point did not follow the pointer: it came {:.0}% of the {:.3} m drag",
            followed * 100.0,
            drag.length()
        ));
    }
    Progress::Passed(format!(
        "grab: dragged point {i} of body {b}, it came {:.0}% of the {:.3} m drag",
        followed * 100.0,
        drag.length()
    ))
}

/// Releases the button: the grab lets go.
fn grab_release(world: &mut World, now: &mut Now) -> Progress {
    if now.frames == 0 {
        let pointer = *world.resource::<Pointer>();
        set_pointer(world, pointer.position, false, false);
        return Progress::Wait;
    }
    if world.resource::<Grab>().is_holding() {
        return Progress::Failed("releasing the button did not let go".into());
    }
    Progress::Passed("grab released".into())
}

/// Turns the camera with a right-button drag and zooms with the wheel, through Bevy's input.
fn camera_turn_and_zoom(world: &mut World, now: &mut Now) -> Progress {
    let Some(window) = window(world) else {
        return Progress::Failed("no window".into());
    };
    let button = |state| MouseButtonInput {
        button: MouseButton::Right,
        state,
        window,
    };
    match now.frames {
        0 => {
            now.memo.orbit = orbit(world);
            world.write_message(button(ButtonState::Pressed));
            Progress::Wait
        }
        1..=5 => {
            world.write_message(MouseMotion {
                delta: Vec2::new(25.0, 0.0),
            });
            Progress::Wait
        }
        6 => {
            world.write_message(button(ButtonState::Released));
            world.write_message(MouseWheel {
                unit: MouseScrollUnit::Line,
                x: 0.0,
                y: 2.0,
                window,
                phase: TouchPhase::Moved,
            });
            Progress::Wait
        }
        7 | 8 => Progress::Wait,
        _ => {
            let (Some(before), Some(after)) = (now.memo.orbit, orbit(world)) else {
                return Progress::Failed("no orbit camera".into());
            };
            if (after.yaw - before.yaw).abs() < 0.1 {
                return Progress::Failed(format!(
                    "dragging did not turn the camera (yaw {} -> {})",
                    before.yaw, after.yaw
                ));
            }
            if after.distance >= before.distance {
                return Progress::Failed("scrolling did not bring the camera closer".into());
            }
            Progress::Passed(format!(
                "camera: turned {:.2} rad, zoomed {:.2} -> {:.2} m",
                after.yaw - before.yaw,
                before.distance,
                after.distance
            ))
        }
    }
}

/// Pauses: the frame count stays.
fn pause(world: &mut World, now: &mut Now) -> Progress {
    let (frame, memo) = (now.frame, &mut *now.memo);
    match now.frames {
        0 => {
            world.write_message(ViewerCommand::SetPaused(true));
            Progress::Wait
        }
        2 => {
            memo.frame = frame;
            Progress::Wait
        }
        10 => {
            if frame != memo.frame || !world.resource::<WobbleControls>().paused {
                return Progress::Failed(format!("paused at frame {} but now at {frame}", memo.frame));
            }
            Progress::Passed(format!("pause: held at frame {frame} for 8 drawn frames"))
        }
        _ => Progress::Wait,
    }
}

/// Steps while paused: exactly one frame.
fn step_one_frame(world: &mut World, now: &mut Now) -> Progress {
    let (frame, memo) = (now.frame, &mut *now.memo);
    match now.frames {
        0 => {
            memo.frame = frame;
            world.write_message(ViewerCommand::Step);
            Progress::Wait
        }
        8 => {
            if frame != memo.frame + 1 {
                return Progress::Failed(format!("one step went from frame {} to {frame}", memo.frame));
            }
            Progress::Passed(format!("step: frame {} -> {frame}", memo.frame))
        }
        _ => Progress::Wait,
    }
}

/// Slow motion: simulated time runs at most a quarter of real time.
fn slow_motion(world: &mut World, now: &mut Now) -> Progress {
    let (time, memo) = (now.time, &mut *now.memo);
    match now.frames {
        0 => {
            world.write_message(ViewerCommand::SetSpeed(0.25));
            world.write_message(ViewerCommand::SetPaused(false));
            Progress::Wait
        }
        2 => {
            memo.time = time;
            memo.real = Some(Instant::now());
            Progress::Wait
        }
        f if f < 30 => Progress::Wait,
        _ => {
            let real = memo.real.map_or(0.0, |r| r.elapsed().as_secs_f64());
            let simulated = time - memo.time;
            let speed = world.resource::<Time<Virtual>>().relative_speed();
            world.write_message(ViewerCommand::SetSpeed(1.0));
            if speed != 0.25 {
                return Progress::Failed(format!("speed is {speed}, not 0.25"));
            }
            let frame_time = f64::from(now.model.frame_time);
            if simulated <= 0.0 || simulated > 0.25 * real + 2.0 * frame_time {
                return Progress::Failed(format!("{simulated:.3} s simulated in {real:.3} s at speed 0.25"));
            }
            Progress::Passed(format!("slow motion: {simulated:.3} s simulated in {real:.3} s"))
        }
    }
}

/// A setting the panel changes while the scene runs.
#[derive(Clone, Copy)]
enum Setting {
    /// The first body's spring stiffness.
    Stiffness,
    /// The first body's spring damping.
    Damping,
    /// The substeps of a frame.
    Substeps,
}

impl Setting {
    fn name(self) -> &'static str {
        match self {
            Setting::Stiffness => "stiffness",
            Setting::Damping => "damping",
            Setting::Substeps => "substeps",
        }
    }

    /// The value to set, a change from the description's, and the command that sets it.
    fn change(self, file: &SceneFile) -> (f32, ViewerCommand) {
        let body = &file.bodies[0];
        match self {
            Setting::Stiffness => {
                let stiffness = body.stiffness * 1.5;
                (stiffness, ViewerCommand::SetStiffness { body: 0, stiffness })
            }
            Setting::Damping => {
                let damping = body.damping * 1.5 + 0.01;
                (damping, ViewerCommand::SetDamping { body: 0, damping })
            }
            Setting::Substeps => {
                let substeps = (file.substeps + 1) as f32;
                (substeps, ViewerCommand::SetSubsteps(substeps as u32))
            }
        }
    }

    /// The value the running model has.
    fn value(self, model: &SceneModel) -> f32 {
        match self {
            Setting::Stiffness => model.bodies[0].settings.stiffness,
            Setting::Damping => model.bodies[0].settings.damping,
            Setting::Substeps => model.substeps as f32,
        }
    }
}

/// Stiffness, live: the scene goes on from where it was.
fn stiffness(world: &mut World, now: &mut Now) -> Progress {
    live_setting(world, now, Setting::Stiffness)
}

/// Damping, live: the scene goes on from where it was.
fn damping(world: &mut World, now: &mut Now) -> Progress {
    live_setting(world, now, Setting::Damping)
}

/// Substeps, live: the scene goes on from where it was.
fn substeps(world: &mut World, now: &mut Now) -> Progress {
    live_setting(world, now, Setting::Substeps)
}

/// Changes `setting` while the scene runs: the model takes the new value and the scene goes on
/// from where it was.
fn live_setting(world: &mut World, now: &mut Now, setting: Setting) -> Progress {
    let (time, memo) = (now.time, &mut *now.memo);
    if now.frames == 0 {
        memo.time = time;
        let (value, command) = setting.change(&now.session.file);
        memo.value = value;
        world.write_message(command);
        return Progress::Wait;
    }
    if now.frames < 4 {
        return Progress::Wait;
    }
    let (name, got) = (setting.name(), setting.value(&now.model));
    if let Some(refusal) = &now.session.refusal {
        return Progress::Failed(format!("{name} refused: {refusal}"));
    }
    if got != memo.value {
        return Progress::Failed(format!("{name} is {got}, not {}", memo.value));
    }
    if time < memo.time {
        return Progress::Failed(format!("changing {name} restarted the scene"));
    }
    Progress::Passed(format!("{name} -> {got} at t = {time:.2} s, the scene went on"))
}

/// The first body's springs to its 8 nearest neighbours.
fn nearest_8(world: &mut World, now: &mut Now) -> Progress {
    nearest_neighbours(world, now, 8)
}

/// The first body's springs to its 5 nearest neighbours.
fn nearest_5(world: &mut World, now: &mut Now) -> Progress {
    nearest_neighbours(world, now, 5)
}

/// Rebuilds the first body's springs to each point's `k` nearest: the model has that topology
/// and springs.
fn nearest_neighbours(world: &mut World, now: &mut Now, k: i64) -> Progress {
    if now.frames == 0 {
        now.memo.time = now.time;
        world.write_message(ViewerCommand::SetSprings {
            body: 0,
            springs: SpringsDesc::NearestNeighbours { k },
        });
        return Progress::Wait;
    }
    if now.frames < 4 {
        return Progress::Wait;
    }
    if let Some(refusal) = &now.session.refusal {
        return Progress::Failed(format!("nearest neighbours K = {k} refused: {refusal}"));
    }
    let topology = &now.model.bodies[0].settings.topology;
    if *topology != (Topology::NearestNeighbours { k: k as usize }) {
        return Progress::Failed(format!("the topology is {}, not K = {k} nearest", topology.label()));
    }
    let springs = world.resource::<WobbleSimulation>().with(|s| s.spring_count());
    if springs == 0 {
        return Progress::Failed("no springs after the topology change".into());
    }
    Progress::Passed(format!("topology -> {}, {springs} springs", topology.label()))
}

/// Switches to each architecture in turn: each that can run here does, from the same state; oop
/// is refused.
fn architectures(world: &mut World, now: &mut Now) -> Progress {
    let order = [Arch::Ecs, Arch::OopMaster, Arch::Oop, Arch::Soa];
    let frames = now.frames;
    let index = (frames / 4) as usize;
    if frames.is_multiple_of(4) && index < order.len() {
        world.write_message(ViewerCommand::SetArch(order[index]));
        return Progress::Wait;
    }
    if frames % 4 != 3 {
        return Progress::Wait;
    }
    let wanted = order[index];
    let running = world.resource::<WobbleScene>().arch;
    if wanted == Arch::Oop {
        if now.session.refusal.is_none() || running == Arch::Oop {
            return Progress::Failed("the oop architecture was not refused".into());
        }
    } else if running != wanted || now.session.arch != wanted {
        return Progress::Failed(format!("asked for {wanted}, running {running}"));
    }
    if index + 1 < order.len() {
        return Progress::Wait;
    }
    Progress::Passed("architecture: ecs, oop-master and soa ran; oop was refused".into())
}

/// Resets: back to the start, keeping the settings.
fn reset(world: &mut World, now: &mut Now) -> Progress {
    let (time, memo) = (now.time, &mut *now.memo);
    match now.frames {
        0 => {
            memo.time = time;
            world.write_message(ViewerCommand::Reset);
            Progress::Wait
        }
        f if f < 3 => Progress::Wait,
        _ => {
            if time >= memo.time {
                return Progress::Failed(format!("reset went on at t = {time:.2} s"));
            }
            Progress::Passed(format!("reset: t = {:.2} s -> {time:.2} s", memo.time))
        }
    }
}

/// Shows the point spheres and spring lines, then hides them again.
fn display(world: &mut World, now: &mut Now) -> Progress {
    let all = WobbleDisplay {
        skins: true,
        points: true,
        springs: true,
    };
    match now.frames {
        0 => {
            // Paused, so the springs rebuilt every frame hold still while they are counted.
            world.write_message(ViewerCommand::SetPaused(true));
            world.write_message(ViewerCommand::SetDisplay(all));
            Progress::Wait
        }
        f if f < 4 => Progress::Wait,
        4 => {
            let springs = world.resource::<WobbleSimulation>().with(|s| s.spring_count());
            let lines = world.resource::<SpringLinesDrawn>().0;
            if lines != springs {
                return Progress::Failed(format!("{lines} spring lines drawn for {springs} springs"));
            }
            let (shown, total) = optional_spheres(world);
            if shown != total {
                return Progress::Failed(format!("{shown} of {total} point spheres shown"));
            }
            now.memo.value = total as f32;
            world.write_message(ViewerCommand::SetDisplay(WobbleDisplay::default()));
            Progress::Wait
        }
        f if f < 8 => Progress::Wait,
        _ => {
            let (shown, _) = optional_spheres(world);
            let lines = world.resource::<SpringLinesDrawn>().0;
            if shown != 0 || lines != 0 {
                return Progress::Failed(format!("{shown} spheres and {lines} lines still drawn"));
            }
            world.write_message(ViewerCommand::SetPaused(false));
            Progress::Passed(format!(
                "display: {} point spheres and every spring line shown, then hidden",
                now.memo.value
            ))
        }
    }
}

/// Frames the camera on the scene again, for the next scene's checks.
fn frame_camera(world: &mut World, now: &mut Now) -> Progress {
    match now.frames {
        0 => {
            world.write_message(ViewerCommand::FrameCamera);
            Progress::Wait
        }
        f if f < 2 => Progress::Wait,
        _ => Progress::Next,
    }
}
