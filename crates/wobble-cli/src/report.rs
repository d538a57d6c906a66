//! What `wobble run` writes: the per-frame trace (CSV) and the final state (JSON).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use wobble_engine::diagnostics::{FrameMetrics, SceneState};

use crate::CliError;

/// The header of the trace CSV.
pub const TRACE_HEADER: &str = "frame,time,com_x,com_y,com_z,momentum_x,momentum_y,momentum_z,kinetic_energy,spring_energy,gravity_energy,min_y,max_speed,springs,contacts";

/// One CSV row per frame.
pub struct TraceWriter {
    path: PathBuf,
    out: BufWriter<File>,
}

impl TraceWriter {
    /// Creates the file and writes the header.
    pub fn create(path: &Path) -> Result<Self, CliError> {
        let file = File::create(path).map_err(|source| CliError::Output {
            path: path.to_path_buf(),
            source,
        })?;
        let mut w = Self {
            path: path.to_path_buf(),
            out: BufWriter::new(file),
        };
        w.line(format_args!("{TRACE_HEADER}"))?;
        Ok(w)
    }

    /// Writes the row of one frame.
    pub fn row(
        &mut self,
        frame: u64,
        time: f64,
        m: &FrameMetrics,
        springs: usize,
        contacts: u32,
    ) -> Result<(), CliError> {
        let (c, p) = (m.center_of_mass, m.momentum);
        self.line(format_args!(
            "{frame},{time:.6},{},{},{},{},{},{},{:.9e},{:.9e},{:.9e},{},{},{springs},{contacts}",
            c.x, c.y, c.z, p.x, p.y, p.z, m.kinetic_energy, m.spring_energy, m.gravity_energy, m.min_y, m.max_speed
        ))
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
