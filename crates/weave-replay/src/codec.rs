//! Encoding frames into columns, the file's JSON envelope, and decoding (the viewer decodes the
//! same layout in JavaScript; tests here pin both sides to [`crate::format`]).

use std::io::{Read, Write};
use std::path::Path;

use base64::Engine;
use serde::{Deserialize, Serialize};

use crate::error::ReplayError;
use crate::format::{Replay, ReplayHeader, VehicleSample, FORMAT};

/// Quantise and append one frame's columns to `out`.
pub(crate) fn encode_frame(
    header: &ReplayHeader,
    vehicles: &[VehicleSample],
    cells: Option<&[f64]>,
    out: &mut Vec<u8>,
) {
    let road = &header.road;
    for v in vehicles {
        out.extend_from_slice(&v.id.to_le_bytes());
    }
    for v in vehicles {
        let q = ((v.x - road.x_start_m) / header.x_quantum_m).round().clamp(0.0, u16::MAX as f64) as u16;
        out.extend_from_slice(&q.to_le_bytes());
    }
    for v in vehicles {
        let q = (v.y / header.y_quantum_m).round().clamp(i16::MIN as f64, i16::MAX as f64) as i16;
        out.extend_from_slice(&q.to_le_bytes());
    }
    for v in vehicles {
        let q = (v.heading * 1e4).round().clamp(i16::MIN as f64, i16::MAX as f64) as i16;
        out.extend_from_slice(&q.to_le_bytes());
    }
    for v in vehicles {
        let q = (v.speed * 100.0).round().clamp(0.0, u16::MAX as f64) as u16;
        out.extend_from_slice(&q.to_le_bytes());
    }
    out.extend(vehicles.iter().map(|v| v.flags));
    if let Some(c) = cells {
        for &value in c {
            out.extend_from_slice(&(value as f32).to_le_bytes());
        }
    }
}

/// A decoded frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub time_s: f64,
    /// Vehicles with `lane` set from y (lane borders at multiples of the lane width).
    pub vehicles: Vec<VehicleSample>,
    /// Cell values, cell-major, when the frame has them.
    pub cell_values: Option<Vec<f32>>,
}

impl ReplayHeader {
    /// Byte offset of every frame in the data block, plus the total as the last entry; checks
    /// that the index columns have one entry per frame.
    pub fn offsets(&self) -> Result<Vec<usize>, ReplayError> {
        let h = self;
        let n = h.frames.len();
        let f = &h.frames;
        for (name, len) in [
            ("frames.vehicles", f.vehicles.len()),
            ("frames.has_cell_values", f.has_cell_values.len()),
            ("frames.speed_kmh", f.speed_kmh.len()),
            ("frames.exit_flow_veh_per_lane_h", f.exit_flow_veh_per_lane_h.len()),
            ("frames.misses", f.misses.len()),
        ] {
            if len != n {
                return Err(ReplayError::Data(format!("`{name}` has {len} entries, `frames.time_s` {n}")));
            }
        }
        // Absent in files written before it existed; otherwise one entry per frame.
        let correct = f.correct_exit_flow_veh_per_lane_h.len();
        if correct != 0 && correct != n {
            return Err(ReplayError::Data(format!(
                "`frames.correct_exit_flow_veh_per_lane_h` has {correct} entries, `frames.time_s` {n}"
            )));
        }
        let mut offsets = Vec::with_capacity(n + 1);
        let mut at = 0usize;
        for k in 0..n {
            offsets.push(at);
            at = at
                .checked_add(h.frame_bytes(k))
                .ok_or_else(|| ReplayError::Data(format!("frame {k}: size overflows")))?;
        }
        offsets.push(at);
        Ok(offsets)
    }
}

impl Replay {
    /// Byte offset of every frame, plus the total as the last entry; checks the data length.
    pub fn offsets(&self) -> Result<Vec<usize>, ReplayError> {
        let offsets = self.header.offsets()?;
        let at = offsets[offsets.len() - 1];
        if at != self.data.len() {
            return Err(ReplayError::Data(format!(
                "the index describes {at} bytes of frames, the data block holds {}",
                self.data.len()
            )));
        }
        Ok(offsets)
    }

    /// Decode frame `k` (offsets from [`Replay::offsets`]).
    pub fn frame(&self, offsets: &[usize], k: usize) -> Frame {
        let h = &self.header;
        let n = h.frames.vehicles[k] as usize;
        let b = &self.data[offsets[k]..offsets[k + 1]];
        let u16_at = |col: usize, i: usize| u16::from_le_bytes([b[col + 2 * i], b[col + 2 * i + 1]]);
        let (c_x, c_y, c_h, c_v, c_f) = (4 * n, 6 * n, 8 * n, 10 * n, 12 * n);
        let w = h.road.lane_width_m;
        let vehicles = (0..n)
            .map(|i| {
                let y = h.y_quantum_m * f64::from(u16_at(c_y, i) as i16);
                VehicleSample {
                    id: u32::from_le_bytes(b[4 * i..4 * i + 4].try_into().expect("4 bytes")),
                    lane: (y / w).floor().clamp(0.0, f64::from(h.road.lanes.saturating_sub(1))) as u8,
                    x: h.road.x_start_m + h.x_quantum_m * f64::from(u16_at(c_x, i)),
                    y,
                    heading: 1e-4 * f64::from(u16_at(c_h, i) as i16),
                    speed: 0.01 * f64::from(u16_at(c_v, i)),
                    flags: b[c_f + i],
                }
            })
            .collect();
        let cell_values = h.frames.has_cell_values[k]
            .then(|| b[13 * n..].chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes"))).collect());
        Frame { time_s: h.frames.time_s[k], vehicles, cell_values }
    }

    /// The file's JSON text: `{"header": ..., "data": base64(gzip(frames))}`.
    pub fn to_json(&self) -> Result<String, ReplayError> {
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::new(6));
        gz.write_all(&self.data).map_err(|e| ReplayError::Data(e.to_string()))?;
        let packed = gz.finish().map_err(|e| ReplayError::Data(e.to_string()))?;
        let file = FileRef { header: &self.header, data: base64::engine::general_purpose::STANDARD.encode(packed) };
        serde_json::to_string(&file).map_err(|e| ReplayError::Data(e.to_string()))
    }

    /// Parse and check a replay file's JSON text; `path` names the file in errors.
    pub fn from_json(text: &str, path: &Path) -> Result<Self, ReplayError> {
        let file: FileOwned =
            serde_json::from_str(text).map_err(|source| ReplayError::Json { path: path.to_path_buf(), source })?;
        if file.header.format != FORMAT {
            return Err(ReplayError::field("format", format!("`{}` is not `{FORMAT}`", file.header.format)));
        }
        let packed = base64::engine::general_purpose::STANDARD
            .decode(file.data.as_bytes())
            .map_err(|e| ReplayError::Data(format!("base64: {e}")))?;
        // Inflate no more than the index describes (plus one byte to detect excess): a
        // hand-edited file must not exhaust memory.
        let expected = *file.header.offsets()?.last().expect("offsets end with the total");
        let mut data = Vec::new();
        flate2::read::GzDecoder::new(packed.as_slice())
            .take(expected as u64 + 1)
            .read_to_end(&mut data)
            .map_err(|e| ReplayError::Data(format!("gzip: {e}")))?;
        let replay = Replay { header: file.header, data };
        replay.offsets()?;
        Ok(replay)
    }

    /// Read `replay.json`.
    pub fn read(path: &Path) -> Result<Self, ReplayError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| ReplayError::Io { path: path.to_path_buf(), source })?;
        Self::from_json(&text, path)
    }

    /// Write `replay.json` atomically.
    pub fn write(&self, path: &Path) -> Result<(), ReplayError> {
        crate::html::write_atomic(path, self.to_json()?.as_bytes())
    }
}

#[derive(Serialize)]
struct FileRef<'a> {
    header: &'a ReplayHeader,
    data: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileOwned {
    header: ReplayHeader,
    data: String,
}
