//! Recorded QP sets: the [`LaneProblem`]s of a real run, so that every solver can be compared on
//! the same problems (the QPs are rebuilt from them by the deterministic [`build`](crate::formulation::build)).
//!
//! File format (all numbers little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `WEAVEQP4` (still read: `WEAVEQP3` files, written before the body ends existed, `WEAVEQP2` files, without streams, and `WEAVEQP1` files, written before the target speed existed) |
//! | 4 + k | u32 length k, then k bytes of UTF-8 header text (generating command, seed) |
//! | repeated | u32 length L, then L bytes: u64 stream (absent before `WEAVEQP3`; [`stream_key`]) and one problem record |
//!
//! A problem record: f64 x0[4], lf, lr, y_terminal, y_min, y_max, v_max, u_min[2], u_max[2],
//! px_hat, y_dest, v_free, v_target (absent in `WEAVEQP1`: there it equals v_free),
//! body_ends[2] (absent before `WEAVEQP4`: there they are 0); weights effort, exit_x, exit_y, vel, acc; config u32 horizon P, f64
//! dt, chi, circle_radius, margin, time_gap_leader, time_gap_follower, max_heading, lane_width; P reference states f64[4]; u32
//! neighbour count, then per neighbour u8 role (0 leader, 1 follower, 2 side, 3 leader on the planned speed), f64 speed, lf, lr,
//! and P f64[3] trajectory points.

use std::io::{self, Read, Write};

use crate::formulation::{LaneProblem, MpcConfig, MpcWeights, Neighbour, Role};

const MAGIC: &[u8; 8] = b"WEAVEQP4";
/// The third format, without the body ends.
const MAGIC_V3: &[u8; 8] = b"WEAVEQP3";
/// The second format, without streams.
const MAGIC_V2: &[u8; 8] = b"WEAVEQP2";
/// The first format, without the target speed.
const MAGIC_V1: &[u8; 8] = b"WEAVEQP1";

struct Enc(Vec<u8>);
impl Enc {
    fn f(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
}

struct Dec<'a>(&'a [u8]);
impl Dec<'_> {
    fn take(&mut self, n: usize) -> io::Result<&[u8]> {
        if self.0.len() < n {
            return Err(io::Error::new(io::ErrorKind::InvalidData, "truncated QP record"));
        }
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        Ok(a)
    }
    fn f(&mut self) -> io::Result<f64> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    fn u(&mut self) -> io::Result<u32> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")))
    }
    fn b(&mut self) -> io::Result<u8> {
        Ok(self.take(1)?[0])
    }
}

fn encode(p: &LaneProblem) -> Vec<u8> {
    let mut e = Enc(Vec::with_capacity(3000));
    for v in p.x0 {
        e.f(v);
    }
    for v in [p.lf, p.lr, p.y_terminal, p.y_min, p.y_max, p.v_max, p.u_min[0], p.u_min[1], p.u_max[0], p.u_max[1]] {
        e.f(v);
    }
    for v in [p.px_hat, p.y_dest, p.v_free, p.v_target, p.body_ends[0], p.body_ends[1]] {
        e.f(v);
    }
    let w = p.weights;
    for v in [w.effort, w.exit_x, w.exit_y, w.vel, w.acc] {
        e.f(v);
    }
    let c = p.config;
    e.u(c.horizon as u32);
    for v in
        [c.dt, c.chi, c.circle_radius, c.margin, c.time_gap_leader, c.time_gap_follower, c.max_heading, c.lane_width]
    {
        e.f(v);
    }
    for r in &p.reference {
        for v in r {
            e.f(*v);
        }
    }
    e.u(p.neighbours.len() as u32);
    for n in &p.neighbours {
        e.0.push(match n.role {
            Role::Leader => 0,
            Role::Follower => 1,
            Role::Side => 2,
            Role::LeaderPlannedSpeed => 3,
        });
        for v in [n.speed, n.lf, n.lr] {
            e.f(v);
        }
        for q in &n.traj {
            for v in q {
                e.f(*v);
            }
        }
    }
    e.0
}

/// Largest horizon a recorded QP may have [steps] (the default is 16).
pub const MAX_HORIZON: usize = 1000;
/// Most neighbours a recorded QP may have (the controller uses at most 6).
pub const MAX_NEIGHBOURS: u32 = 256;

fn invalid(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, msg)
}

fn decode(bytes: &[u8], version: u8) -> io::Result<LaneProblem> {
    let mut d = Dec(bytes);
    let x0 = [d.f()?, d.f()?, d.f()?, d.f()?];
    let (lf, lr, y_terminal, y_min, y_max, v_max) = (d.f()?, d.f()?, d.f()?, d.f()?, d.f()?, d.f()?);
    let u_min = [d.f()?, d.f()?];
    let u_max = [d.f()?, d.f()?];
    let (px_hat, y_dest, v_free) = (d.f()?, d.f()?, d.f()?);
    let v_target = if version >= 2 { d.f()? } else { v_free };
    let body_ends = if version >= 4 { [d.f()?, d.f()?] } else { [0.0; 2] };
    let weights = MpcWeights { effort: d.f()?, exit_x: d.f()?, exit_y: d.f()?, vel: d.f()?, acc: d.f()? };
    let horizon = d.u()? as usize;
    if !(1..=MAX_HORIZON).contains(&horizon) {
        return Err(invalid(format!("config.horizon = {horizon}, must be 1 to {MAX_HORIZON}")));
    }
    let config = MpcConfig {
        horizon,
        dt: d.f()?,
        chi: d.f()?,
        circle_radius: d.f()?,
        margin: d.f()?,
        time_gap_leader: d.f()?,
        time_gap_follower: d.f()?,
        max_heading: d.f()?,
        lane_width: d.f()?,
    };
    let mut reference = Vec::with_capacity(horizon);
    for _ in 0..horizon {
        reference.push([d.f()?, d.f()?, d.f()?, d.f()?]);
    }
    let count = d.u()?;
    if count > MAX_NEIGHBOURS {
        return Err(invalid(format!("neighbours = {count}, at most {MAX_NEIGHBOURS}")));
    }
    let mut neighbours = Vec::new();
    for _ in 0..count {
        let role = match d.b()? {
            0 => Role::Leader,
            1 => Role::Follower,
            2 => Role::Side,
            3 => Role::LeaderPlannedSpeed,
            r => return Err(io::Error::new(io::ErrorKind::InvalidData, format!("bad neighbour role {r}"))),
        };
        let (speed, nlf, nlr) = (d.f()?, d.f()?, d.f()?);
        let mut traj = Vec::with_capacity(horizon);
        for _ in 0..horizon {
            traj.push([d.f()?, d.f()?, d.f()?]);
        }
        neighbours.push(Neighbour { traj, speed, role, lf: nlf, lr: nlr });
    }
    if !d.0.is_empty() {
        return Err(invalid(format!("{} bytes after the last neighbour", d.0.len())));
    }
    let p = LaneProblem {
        x0,
        lf,
        lr,
        y_terminal,
        y_min,
        y_max,
        body_ends,
        v_max,
        u_min,
        u_max,
        px_hat,
        y_dest,
        v_free,
        v_target,
        reference,
        neighbours,
        weights,
        config,
    };
    check_finite(&p)?;
    Ok(p)
}

/// Every number of a recorded problem must be finite (a NaN would reach the solver).
fn check_finite(p: &LaneProblem) -> io::Result<()> {
    let c = p.config;
    let w = p.weights;
    let named = [
        ("x0", p.x0.iter().all(|v| v.is_finite())),
        ("lf, lr", p.lf.is_finite() && p.lr.is_finite()),
        ("y_terminal, y_min, y_max", p.y_terminal.is_finite() && p.y_min.is_finite() && p.y_max.is_finite()),
        ("v_max", p.v_max.is_finite()),
        ("u_min, u_max", p.u_min.iter().chain(&p.u_max).all(|v| v.is_finite())),
        (
            "px_hat, y_dest, v_free, v_target, body_ends",
            [p.px_hat, p.y_dest, p.v_free, p.v_target, p.body_ends[0], p.body_ends[1]].iter().all(|v| v.is_finite()),
        ),
        ("weights", [w.effort, w.exit_x, w.exit_y, w.vel, w.acc].iter().all(|v| v.is_finite())),
        (
            "config",
            [
                c.dt,
                c.chi,
                c.circle_radius,
                c.margin,
                c.time_gap_leader,
                c.time_gap_follower,
                c.max_heading,
                c.lane_width,
            ]
            .iter()
            .all(|v| v.is_finite()),
        ),
        ("reference", p.reference.iter().flatten().all(|v| v.is_finite())),
        (
            "neighbours",
            p.neighbours.iter().all(|n| {
                [n.speed, n.lf, n.lr].iter().all(|v| v.is_finite()) && n.traj.iter().flatten().all(|v| v.is_finite())
            }),
        ),
    ];
    match named.iter().find(|(_, ok)| !ok) {
        Some((field, _)) => Err(invalid(format!("`{field}` holds a number that is not finite"))),
        None => Ok(()),
    }
}

/// Write a QP set with a header text; every problem is its own stream (see [`write_streams`]).
pub fn write_set(w: &mut impl Write, header: &str, problems: &[LaneProblem]) -> io::Result<()> {
    let streams: Vec<u64> = (0..problems.len() as u64).collect();
    write_streams(w, header, problems, &streams)
}

/// Write a QP set with a header text and the stream of every problem: the problems of one
/// stream are the consecutive QPs of one solver object in the loop (one CAV and lane option,
/// [`stream_key`]), so that a replay can keep one solver per stream as the loop does.
pub fn write_streams(w: &mut impl Write, header: &str, problems: &[LaneProblem], streams: &[u64]) -> io::Result<()> {
    assert_eq!(problems.len(), streams.len(), "one stream per problem");
    w.write_all(MAGIC)?;
    w.write_all(&(header.len() as u32).to_le_bytes())?;
    w.write_all(header.as_bytes())?;
    for (p, st) in problems.iter().zip(streams) {
        let b = encode(p);
        w.write_all(&(b.len() as u32 + 8).to_le_bytes())?;
        w.write_all(&st.to_le_bytes())?;
        w.write_all(&b)?;
    }
    Ok(())
}

/// The stream of a CAV's QPs for one lane option (0: keep the lane, 1: change).
pub fn stream_key(vehicle: u32, option: usize) -> u64 {
    (u64::from(vehicle) << 8) | option.min(255) as u64
}

/// Read a QP set: (header text, problems).
pub fn read_set(r: &mut impl Read) -> io::Result<(String, Vec<LaneProblem>)> {
    let (h, v) = read_streams(r)?;
    Ok((h, v.into_iter().map(|(_, p)| p).collect()))
}

/// Read a QP set with the stream of every problem (files written before streams existed,
/// `WEAVEQP1` and `WEAVEQP2`, read as one stream, 0).
pub fn read_streams(r: &mut impl Read) -> io::Result<(String, Vec<(u64, LaneProblem)>)> {
    let mut all = Vec::new();
    r.read_to_end(&mut all)?;
    let mut d = Dec(&all);
    let version = match d.take(8)? {
        m if m == MAGIC => 4,
        m if m == MAGIC_V3 => 3,
        m if m == MAGIC_V2 => 2,
        m if m == MAGIC_V1 => 1,
        _ => return Err(io::Error::new(io::ErrorKind::InvalidData, "not a weave QP set (bad magic)")),
    };
    let k = d.u()? as usize;
    let header = String::from_utf8(d.take(k)?.to_vec()).map_err(|e| io::Error::new(io::ErrorKind::InvalidData, e))?;
    let mut problems = Vec::new();
    while !d.0.is_empty() {
        let offset = all.len() - d.0.len();
        let at = |e: io::Error| invalid(format!("QP record {} at byte offset {offset}: {e}", problems.len()));
        let l = d.u().map_err(at)? as usize;
        let mut record = Dec(d.take(l).map_err(at)?);
        let stream =
            if version >= 3 { u64::from_le_bytes(record.take(8).map_err(at)?.try_into().expect("8 bytes")) } else { 0 };
        problems.push((stream, decode(record.0, version).map_err(at)?));
    }
    Ok((header, problems))
}
