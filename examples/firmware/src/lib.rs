//! The paper's closed loop with the `f32` controller, written once for the
//! Cortex-M4F firmware and for the host run it is compared with.
//!
//! [`run`] builds `Controller<f32, 16>` from `ControllerParams::paper()` and
//! the paper's plant, reference, disturbance and initial state, then steps
//! the controller every `dt = 1 ms` and integrates the plant over the period
//! by one RK4 step with the torque held, exactly as `omnictrl_core::sim`
//! does (a host test checks it bit for bit). It records the torques of every
//! [`SAMPLE_EVERY`]-th step as bit patterns and an FNV-1a checksum of every
//! step's torque bits; [`Record::write`] prints them in the format both
//! runs share. [`noise_check`] does the same for the core's seeded noise
//! (the `noisy` scenario's signals, generated in `f64`, and one controller
//! step that reads a noisy measurement). Nothing is read and nothing is
//! allocated.
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]

use core::fmt;

use omnictrl_core::linalg::Vec3;
use omnictrl_core::noise::{BandLimited, White};
use omnictrl_core::reference::{Sinusoid, SinusoidDisturbance, Trajectory};
use omnictrl_core::sim::{rk4_step, Initial};
use omnictrl_core::{Controller, ControllerParams, Error, ParamGroup, Plant, PlantParams, RefPoint, State, StepOutput};

/// The RBF capacity of the firmware's controller (the paper uses 11 nodes).
pub const NODES: usize = 16;
/// The firmware's controller.
pub type Ctrl = Controller<f32, NODES>;
/// Its state.
pub type CtrlState = State<f32, NODES>;

/// Controller periods run: the first 20 s of the paper's 60 s scenario at
/// 1 kHz (the reference's slowest axis a third of its period).
pub const STEPS: usize = 20_000;
/// The torques of every `SAMPLE_EVERY`-th step are recorded.
pub const SAMPLE_EVERY: usize = 2_000;
/// How many steps are recorded.
pub const SAMPLES: usize = STEPS.div_ceil(SAMPLE_EVERY);
/// Wheels of the paper's robot.
pub const WHEELS: usize = 3;
/// Controller period, s.
pub const DT: f32 = 1e-3;

/// FNV-1a, 32 bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fnv1a(pub u32);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0x811c_9dc5)
    }
}

impl Fnv1a {
    /// Hashes the four little-endian bytes of `word`.
    pub fn word(&mut self, word: u32) {
        for b in word.to_le_bytes() {
            self.0 = (self.0 ^ u32::from(b)).wrapping_mul(0x0100_0193);
        }
    }
}

/// The loop's plant, reference, disturbance, controller and state.
#[derive(Debug, Clone)]
pub struct PaperLoop {
    /// The simulated robot.
    pub plant: Plant<f32>,
    /// The controller (never changes after construction).
    pub ctrl: Ctrl,
    /// Everything of the controller that evolves.
    pub state: CtrlState,
    /// The paper's reference `q_r(t)`.
    pub reference: Sinusoid<f32>,
    /// The paper's disturbance `d(t)`.
    pub disturbance: SinusoidDisturbance<f32>,
    /// Pose (m, m, rad).
    pub q: Vec3<f32>,
    /// Body velocity (m/s, m/s, rad/s).
    pub v: Vec3<f32>,
    /// `d(t_k)`, carried over from the last RK4 step.
    pub d: Vec3<f32>,
    /// The next step's index.
    pub k: usize,
}

impl PaperLoop {
    /// The paper's run at `t = 0`.
    pub fn new() -> Result<Self, Error> {
        let plant = Plant::new(PlantParams::paper(), ParamGroup::Plant)?;
        let reference = Sinusoid::paper();
        let disturbance = SinusoidDisturbance::paper();
        let init = Initial::paper();
        let (ctrl, state) = paper_controller(&init, &reference.eval(0.0))?;
        let d = omnictrl_core::reference::Disturbance::eval(&disturbance, 0.0);
        Ok(PaperLoop { plant, ctrl, state, reference, disturbance, q: init.q, v: init.v, d, k: 0 })
    }

    /// One controller period: the controller at `t_k` (through `control`,
    /// which the firmware times), then the plant over `[t_k, t_k + dt)`.
    pub fn step<F>(&mut self, control: F) -> StepOutput<f32>
    where
        F: FnOnce(&Ctrl, &mut CtrlState, f32, &Vec3<f32>, &Vec3<f32>, &RefPoint<f32>, f32) -> StepOutput<f32>,
    {
        // t_k = k dt, computed as the core's simulator does.
        let t = self.k as f32 * DT;
        let r = self.reference.eval(t);
        let out = control(&self.ctrl, &mut self.state, t, &self.q, &self.v, &r, DT);
        let tau = self.plant.delivered(t, &out.tau);
        self.d = rk4_step(&self.plant, &self.disturbance, t, DT, &mut self.q, &mut self.v, &tau, &self.d);
        self.k += 1;
        out
    }
}

/// The paper's controller and its state at the start `init` with the
/// reference `r` there: what a robot's firmware does once, at start-up.
/// Kept out of line, so that its code and its stack show as one function's.
#[inline(never)]
pub fn paper_controller(init: &Initial<f32>, r: &RefPoint<f32>) -> Result<(Ctrl, CtrlState), Error> {
    let ctrl = Ctrl::new(ControllerParams::paper())?;
    let state = ctrl.init_state(&init.q, &init.v, r, &init.aux);
    Ok((ctrl, state))
}

/// One controller step, kept out of line so that the firmware's timing
/// brackets it and its code shows as one symbol.
#[inline(never)]
pub fn control(
    ctrl: &Ctrl,
    state: &mut CtrlState,
    t: f32,
    q: &Vec3<f32>,
    v: &Vec3<f32>,
    r: &RefPoint<f32>,
    dt: f32,
) -> StepOutput<f32> {
    ctrl.step(state, t, q, v, r, dt)
}

/// What a run leaves to compare.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Record {
    /// The torque bits of steps 0, `SAMPLE_EVERY`, 2 `SAMPLE_EVERY`, ...
    pub samples: [[u32; WHEELS]; SAMPLES],
    /// FNV-1a of every step's torque bits, wheel by wheel.
    pub checksum: Fnv1a,
    /// The pose bits after the last step.
    pub q_end: [u32; 3],
    /// Steps whose state was outside the constraint set.
    pub violations: usize,
    /// Steps whose torque was not finite.
    pub non_finite: usize,
}

impl Default for Record {
    fn default() -> Self {
        Record {
            samples: [[0; WHEELS]; SAMPLES],
            checksum: Fnv1a::default(),
            q_end: [0; 3],
            violations: 0,
            non_finite: 0,
        }
    }
}

impl Record {
    /// Records the output of step `k`.
    pub fn push(&mut self, k: usize, out: &StepOutput<f32>) {
        let bits: [u32; WHEELS] = core::array::from_fn(|i| out.tau[i].to_bits());
        for b in bits {
            self.checksum.word(b);
        }
        if k.is_multiple_of(SAMPLE_EVERY) {
            if let Some(s) = self.samples.get_mut(k / SAMPLE_EVERY) {
                *s = bits;
            }
        }
        if !out.report.constraint_ok {
            self.violations += 1;
        }
        if !out.tau[..WHEELS].iter().all(|x| x.is_finite()) {
            self.non_finite += 1;
        }
    }

    /// The lines both runs print and the comparison reads: `tau` (step,
    /// then one torque bit pattern per wheel), `q_end`, `fnv1a`, and the
    /// constraint and finiteness counts.
    pub fn write<W: fmt::Write>(&self, w: &mut W) -> fmt::Result {
        for (i, s) in self.samples.iter().enumerate() {
            writeln!(w, "tau {:5} {:#010x} {:#010x} {:#010x}", i * SAMPLE_EVERY, s[0], s[1], s[2])?;
        }
        let q = self.q_end;
        writeln!(w, "q_end {:#010x} {:#010x} {:#010x}", q[0], q[1], q[2])?;
        writeln!(w, "fnv1a {:#010x} over {} steps x {} wheels", self.checksum.0, STEPS, WHEELS)?;
        writeln!(w, "violations {} non_finite {}", self.violations, self.non_finite)
    }
}

/// Runs the loop for [`STEPS`] periods, the controller called through
/// `control` (which must call [`control`] or `Controller::step`).
pub fn run<F>(lp: &mut PaperLoop, mut control: F) -> Record
where
    F: FnMut(&Ctrl, &mut CtrlState, f32, &Vec3<f32>, &Vec3<f32>, &RefPoint<f32>, f32) -> StepOutput<f32>,
{
    let mut rec = Record::default();
    for k in 0..STEPS {
        let out = lp.step(&mut control);
        rec.push(k, &out);
    }
    rec.q_end = lp.q.map(f32::to_bits);
    rec
}

/// Periods of the noise [`noise_check`] generates.
pub const NOISE_PERIODS: usize = 1_000;

/// The seed of the `noisy` scenario.
const NOISE_SEED: u64 = 1;

/// What [`noise_check`] leaves to compare.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NoiseRecord {
    /// FNV-1a of the bits of every sample of the disturbance noise and the
    /// measurement noise on q and V over [`NOISE_PERIODS`] periods.
    pub checksum: Fnv1a,
    /// The torque bits of the controller's first step on the noisy measurement.
    pub tau: [u32; WHEELS],
}

/// The `noisy` scenario's noise on this target: its band-limited
/// disturbance noise (0.2 per axis, 2 Hz) and its measurement noise (5 mm,
/// 5 mrad and 0.02 m/s, rad/s) over [`NOISE_PERIODS`] periods, hashed bit by
/// bit; then the paper's controller's first step reading the initial state
/// plus the measurement noise of period 0.
#[inline(never)]
pub fn noise_check() -> Result<NoiseRecord, Error> {
    let band = BandLimited::new(NOISE_SEED, [0.2; 3], 2.0, f64::from(DT))?;
    let white = White::new(NOISE_SEED, [0.005; 3], [0.02; 3])?;
    let mut checksum = Fnv1a::default();
    let mut state = band.start();
    for k in 0..NOISE_PERIODS {
        let d = band.next(&mut state);
        let (q, v) = white.at::<f64>(k);
        for x in d.iter().chain(&q).chain(&v) {
            let bits = x.to_bits();
            checksum.word(bits as u32); // low word, then high word
            checksum.word((bits >> 32) as u32);
        }
    }
    let init = Initial::paper();
    let reference = Sinusoid::<f32>::paper();
    let r = reference.eval(0.0);
    let (ctrl, mut ctrl_state) = paper_controller(&init, &r)?;
    let (nq, nv) = white.at::<f32>(0);
    let q: Vec3<f32> = core::array::from_fn(|i| init.q[i] + nq[i]);
    let v: Vec3<f32> = core::array::from_fn(|i| init.v[i] + nv[i]);
    let out = control(&ctrl, &mut ctrl_state, 0.0, &q, &v, &r, DT);
    Ok(NoiseRecord { checksum, tau: core::array::from_fn(|i| out.tau[i].to_bits()) })
}

impl NoiseRecord {
    /// The lines both runs print: `noise` (the checksum) and `noisy_tau`.
    pub fn write<W: fmt::Write>(&self, w: &mut W) -> fmt::Result {
        writeln!(w, "noise fnv1a {:#010x} over {} periods x 9 signals", self.checksum.0, NOISE_PERIODS)?;
        let t = self.tau;
        writeln!(w, "noisy_tau {:#010x} {:#010x} {:#010x}", t[0], t[1], t[2])
    }
}

/// The sizes both runs print (the target's are the ones that count: `usize`
/// is 4 bytes there).
pub fn write_sizes<W: fmt::Write>(w: &mut W) -> fmt::Result {
    use core::mem::size_of;
    writeln!(w, "size Controller<f32,16> {}", size_of::<Ctrl>())?;
    writeln!(w, "size State<f32,16> {}", size_of::<CtrlState>())?;
    writeln!(w, "size StepOutput<f32> {}", size_of::<StepOutput<f32>>())?;
    writeln!(w, "size Plant<f32> {}", size_of::<Plant<f32>>())?;
    writeln!(w, "size PaperLoop {}", size_of::<PaperLoop>())
}

#[cfg(test)]
mod tests {
    use super::*;
    use omnictrl_core::sim::{simulate, NoNoise, SimSpec};

    /// The loop above is the core's simulator, step for step and bit for bit.
    #[test]
    fn matches_the_core_simulator() -> Result<(), Error> {
        let mut lp = PaperLoop::new()?;
        let rec = run(&mut lp, control);

        let fresh = PaperLoop::new()?;
        let init = Initial::paper();
        let mut state = fresh.ctrl.init_state(&init.q, &init.v, &fresh.reference.eval(0.0), &init.aux);
        let spec = SimSpec { dt: DT, substeps: 1, n_steps: STEPS };
        let mut sim = Record::default();
        let mut q_end = [0.0_f32; 3];
        simulate(
            &fresh.plant,
            &fresh.ctrl,
            &fresh.reference,
            &fresh.disturbance,
            &NoNoise,
            &spec,
            &init.q,
            &init.v,
            &mut state,
            |row| {
                if row.k < STEPS {
                    sim.push(row.k, &row.out);
                } else {
                    q_end = row.q;
                }
            },
        );
        sim.q_end = q_end.map(f32::to_bits);
        assert_eq!(rec, sim);
        assert_eq!(rec.violations, 0);
        assert_eq!(rec.non_finite, 0);
        Ok(())
    }

    /// The noisy step is the core's simulator's first row with that noise.
    #[test]
    fn the_noisy_step_is_the_core_simulators() -> Result<(), Error> {
        use omnictrl_core::noise::Signals;
        let rec = noise_check()?;
        let lp = PaperLoop::new()?;
        let init = Initial::paper();
        let mut state = lp.ctrl.init_state(&init.q, &init.v, &lp.reference.eval(0.0), &init.aux);
        let noise = Signals { measurement: Some(White::new(NOISE_SEED, [0.005; 3], [0.02; 3])?), disturbance: None };
        let spec = SimSpec { dt: DT, substeps: 1, n_steps: 1 };
        let mut first = [0_u32; WHEELS];
        simulate(
            &lp.plant,
            &lp.ctrl,
            &lp.reference,
            &lp.disturbance,
            &noise,
            &spec,
            &init.q,
            &init.v,
            &mut state,
            |row| {
                if row.k == 0 {
                    first = core::array::from_fn(|i| row.out.tau[i].to_bits());
                }
            },
        );
        assert_eq!(rec.tau, first);
        assert_ne!(rec.checksum, Fnv1a::default());
        Ok(())
    }

    #[test]
    fn fnv1a_of_known_input() {
        // FNV-1a of the bytes "a", "b", "c", "d" is 0xce3479bd.
        let mut h = Fnv1a::default();
        h.word(u32::from_le_bytes(*b"abcd"));
        assert_eq!(h.0, 0xce34_79bd);
    }
}
