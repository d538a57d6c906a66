//! What `wobble run` writes: the per-frame trace (CSV) and the final state (JSON).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use wobble_engine::collision::ColliderContacts;
use wobble_engine::diagnostics::{FrameMetrics, SceneState};

use crate::CliError;

/// The header of the trace CSV, before the colliders' columns.
pub const TRACE_HEADER: &str = "frame,time,com_x,com_y,com_z,momentum_x,momentum_y,momentum_z,kinetic_energy,spring_energy,gravity_energy,min_y,max_speed,springs,contacts";

/// One CSV row per frame.
pub struct TraceWriter {
    path: PathBuf,
    out: BufWriter<File>,
    /// How many colliders have columns.
    colliders: usize,
}

/// The trace's column names of one collider named `name`: how many points touched it in the
/// frame's last step, and the mean force they put on it over the frame (N).
fn collider_columns(name: &str) -> String {
    format!("{name}.contacts,{name}.force_x,{name}.force_y,{name}.force_z")
}

/// The names the colliders' columns go by: each collider's name (characters that would split or
/// quote a CSV field made underscores), or, where two would be the same or one is empty, every
/// one prefixed with its kind and index (`box0:ground`, `shape2:ball`). `colliders` holds the
/// boxes' names, then the shaped colliders'; the first `boxes` are boxes.
fn column_names(colliders: &[String], boxes: usize) -> Vec<String> {
    let plain = |c: char| {
        if c == ',' || c == '"' || c.is_whitespace() {
            '_'
        } else {
            c
        }
    };
    let names: Vec<String> = colliders.iter().map(|name| name.chars().map(plain).collect()).collect();
    let mut sorted: Vec<&String> = names.iter().collect();
    sorted.sort();
    let unique = sorted.windows(2).all(|w| w[0] != w[1]) && names.iter().all(|n| !n.is_empty());
    if unique {
        return names;
    }
    (names.iter().enumerate())
        .map(|(k, name)| match k.checked_sub(boxes) {
            None => format!("box{k}:{name}"),
            Some(s) => format!("shape{s}:{name}"),
        })
        .collect()
}

impl TraceWriter {
    /// Creates the file and writes the header: the frame's columns, then four for each of
    /// `colliders` (the scene's `boxes` boxes, then its shaped colliders, by name).
    pub fn create(path: &Path, colliders: &[String], boxes: usize) -> Result<Self, CliError> {
        let file = File::create(path).map_err(|source| CliError::Output {
            path: path.to_path_buf(),
            source,
        })?;
        let mut w = Self {
            path: path.to_path_buf(),
            out: BufWriter::new(file),
            colliders: colliders.len(),
        };
        let mut header = TRACE_HEADER.to_owned();
        for name in column_names(colliders, boxes) {
            header.push(',');
            header.push_str(&collider_columns(&name));
        }
        w.line(format_args!("{header}"))?;
        Ok(w)
    }

    /// Writes the row of one frame, with each collider's contacts (zeros where there are none
    /// to tell, as before the first frame).
    pub fn row(
        &mut self,
        frame: u64,
        time: f64,
        m: &FrameMetrics,
        (springs, contacts): (usize, u32),
        colliders: Option<&ColliderContacts>,
    ) -> Result<(), CliError> {
        let (c, p) = (m.center_of_mass, m.momentum);
        let mut row = format!(
            "{frame},{time:.6},{},{},{},{},{},{},{:.9e},{:.9e},{:.9e},{},{},{springs},{contacts}",
            c.x, c.y, c.z, p.x, p.y, p.z, m.kinetic_energy, m.spring_energy, m.gravity_energy, m.min_y, m.max_speed
        );
        let reported = colliders.map(|r| r.boxes.iter().chain(&r.shapes).copied().collect::<Vec<_>>());
        for k in 0..self.colliders {
            let contact = reported.as_ref().and_then(|r| r.get(k)).copied().unwrap_or_default();
            let f = contact.force;
            row.push_str(&format!(",{},{:.6e},{:.6e},{:.6e}", contact.contacts, f.x, f.y, f.z));
        }
        self.line(format_args!("{row}"))
    }

    fn line(&mut self, args: std::fmt::Arguments<'_>) -> Result<(), CliError> {
        writeln!(self.out, "{args}").map_err(|source| CliError::Output {
            path: self.path.clone(),
            source,
        })
    }

    /// Flushes to disk.
    pub fn finish(mut self) -> Result<(), CliError> {
        self.out.flush().map_err(|source| CliError::Output {
            path: self.path.clone(),
            source,
        })
    }
}

/// Writes the final state as JSON.
pub fn write_state(path: &Path, scene: &str, state: &SceneState) -> Result<(), CliError> {
    #[derive(serde::Serialize)]
    struct Out<'a> {
        scene: &'a str,
        #[serde(flatten)]
        state: &'a SceneState,
    }
    let err = |source| CliError::Output {
        path: path.to_path_buf(),
        source,
    };
    let file = File::create(path).map_err(err)?;
    let mut w = BufWriter::new(file);
    serde_json::to_writer(&mut w, &Out { scene, state }).map_err(|e| err(std::io::Error::other(e)))?;
    w.flush().map_err(err)
}

#[cfg(test)]
mod tests {
    use super::column_names;

    #[test]
    fn collider_columns_are_named_apart() {
        let names = |list: &[&str]| list.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(column_names(&names(&["ground", "a ball,"]), 1), ["ground", "a_ball_"]);
        assert_eq!(
            column_names(&names(&["wall", "wall", ""]), 1),
            ["box0:wall", "shape0:wall", "shape1:"]
        );
    }
}
