//! Output files, each written atomically (to a temporary name, then renamed).
//!
//! | file | content |
//! |---|---|
//! | `metrics.json` | [`Metrics`]: the same bytes for the same seed and scenario |
//! | `timings.json` | [`Timings`]: wall-clock measures (the only file that differs between identical runs) |
//! | `cumulative.csv` | [`CumulativeRow`](crate::detectors::CumulativeRow) every `record_interval_s` |
//! | `aggregates.csv` | [`AggregateRow`](crate::detectors::AggregateRow) per minute |
//! | `trajectories.csv` | one row per vehicle and step (optional) |

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::metrics::{Metrics, Timings};
use crate::sim::Simulation;

/// Write `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = tmp_path(path);
    {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// sha256 of `bytes` as lower-case hex: the one hash of the project's fingerprints and model
/// cards (weights, policies, settings).
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".tmp");
    path.with_file_name(name)
}

fn csv_bytes<T: serde::Serialize>(rows: &[T]) -> std::io::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(std::io::Error::other)?;
    }
    w.into_inner().map_err(|e| std::io::Error::other(e.to_string()))
}

fn json_bytes<T: serde::Serialize>(value: &T) -> std::io::Result<Vec<u8>> {
    let mut json = serde_json::to_vec_pretty(value).map_err(std::io::Error::other)?;
    json.push(b'\n');
    Ok(json)
}

/// Write `metrics.json`, `timings.json`, `cumulative.csv` and `aggregates.csv` into `dir`.
pub fn write_run(dir: &Path, sim: &Simulation, metrics: &Metrics, timings: &Timings) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    write_atomic(&dir.join("metrics.json"), &json_bytes(metrics)?)?;
    write_atomic(&dir.join("timings.json"), &json_bytes(timings)?)?;
    write_atomic(&dir.join("cumulative.csv"), &csv_bytes(sim.cumulative())?)?;
    write_atomic(&dir.join("aggregates.csv"), &csv_bytes(sim.aggregates())?)?;
    Ok(())
}

/// Streams `trajectories.csv` during a run; the file appears under its name only on `finish`.
pub struct TrajectoryWriter {
    out: BufWriter<File>,
    tmp: PathBuf,
    path: PathBuf,
}

impl TrajectoryWriter {
    pub const HEADER: &'static str = "time,id,kind,origin,destination,lane,x,y,heading,speed,accel,steer,turn_signal\n";

    pub fn create(path: &Path) -> std::io::Result<Self> {
        if let Some(d) = path.parent() {
            std::fs::create_dir_all(d)?;
        }
        let tmp = tmp_path(path);
        let mut out = BufWriter::with_capacity(1 << 20, File::create(&tmp)?);
        out.write_all(Self::HEADER.as_bytes())?;
        Ok(Self { out, tmp, path: path.to_path_buf() })
    }

    /// Append the current state of every vehicle.
    pub fn write_step(&mut self, sim: &Simulation) -> std::io::Result<()> {
        let t = sim.time();
        for v in sim.vehicles() {
            writeln!(
                self.out,
                "{:.1},{},{},{},{},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{}",
                t,
                v.id,
                v.kind.as_str(),
                match v.origin {
                    crate::Origin::Mainline => "mainline",
                    crate::Origin::OnRamp => "onramp",
                },
                match v.destination {
                    crate::Destination::Mainline => "mainline",
                    crate::Destination::OffRamp => "offramp",
                },
                v.lane,
                v.state.x,
                v.state.y,
                v.state.heading,
                v.state.speed,
                v.accel,
                v.steer,
                v.turn_signal()
            )?;
        }
        Ok(())
    }

    /// Flush and move the file to its final name.
    pub fn finish(mut self) -> std::io::Result<()> {
        self.out.flush()?;
        self.out.get_ref().sync_all()?;
        std::fs::rename(&self.tmp, &self.path)
    }
}
