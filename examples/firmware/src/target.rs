//! The Cortex-M4F side: entry, panic handler, semihosting output, the
//! instruction counts (SysTick under QEMU's `-icount`) and the stack's
//! high-water mark (cortex-m-rt paints the stack at reset).
//!
//! Printed besides the shared lines:
//! - `fpu cpacr`: the coprocessor access register; CP10 and CP11 at full
//!   access (`0x00f00000`) is the FPU enabled, which cortex-m-rt does before
//!   `main` on an `eabihf` target.
//! - `calibration`: SysTick ticks over a loop of a known number of
//!   instructions, so that ticks convert to instructions without trusting
//!   the emulator's clock ratio.
//! - `ticks control|period|bracket`: SysTick ticks of one controller step
//!   (the call of `omnictrl_firmware::control`), of one whole period
//!   (controller, reference and the simulated plant's RK4 step) and of an
//!   empty bracket, as mean (x1000), min and max over the run.
//! - `instructions control`: the step's ticks less the bracket's, converted.
//! - `instructions sincosf|expf|sqrtf`: one call of each libm
//!   function the step uses, at a tiny argument, at one inside
//!   [-pi/4, pi/4] and at one outside, indirect call and all.
//! - `cyccnt control`: the DWT cycle counter around the same call (on a
//!   board, cycles; QEMU does not emulate it and reads 0).
//! - `stack setup`: bytes of stack used from reset through the loop's
//!   construction (of the whole stack region); `stack loop`: bytes used
//!   from the top of the stack down to the deepest point of the run (the
//!   frames of `main`, of the one holding the loop's objects and of the
//!   step); `stack step` and `stack construction`: bytes one controller
//!   step, and the construction of the controller and its state, use below
//!   their caller's stack pointer.

use core::fmt::Write;
use core::panic::PanicInfo;

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::{DWT, SYST};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hio};
use omnictrl_core::reference::Sinusoid;
use omnictrl_core::sim::Initial;
use omnictrl_firmware::{control, noise_check, paper_controller, run, write_sizes, PaperLoop, Record};

/// What cortex-m-rt's `paint-stack` writes over the stack at reset.
const PAINT: u32 = 0xcccc_cccc;
/// SysTick's counter is 24 bits wide.
const SYST_MASK: u32 = 0x00ff_ffff;
/// Iterations of the calibration loop (two instructions each).
const CAL_ITERATIONS: u32 = 10_000;

extern "C" {
    /// The top of the stack (cortex-m-rt's linker script).
    static _stack_start: u32;
    /// The lowest address the stack may reach: the end of `.bss` and `.uninit`.
    static _stack_end: u32;
}

/// Count, sum, min and max of a series of tick counts.
#[derive(Clone, Copy)]
struct Stats {
    n: u64,
    sum: u64,
    min: u32,
    max: u32,
}

impl Stats {
    const fn new() -> Self {
        Stats { n: 0, sum: 0, min: u32::MAX, max: 0 }
    }
    fn add(&mut self, x: u32) {
        self.n += 1;
        self.sum += u64::from(x);
        self.min = self.min.min(x);
        self.max = self.max.max(x);
    }
    /// The mean, times 1000.
    fn mean_milli(&self) -> u64 {
        (self.sum * 1000).checked_div(self.n).unwrap_or(0)
    }
}

/// SysTick's current value; it counts down.
#[inline(always)]
fn now() -> u32 {
    SYST::get_current()
}

/// Ticks from `start` to `end` of the down-counting 24-bit SysTick.
#[inline(always)]
fn elapsed(start: u32, end: u32) -> u32 {
    start.wrapping_sub(end) & SYST_MASK
}

/// Runs `2 * n` instructions (`subs`, `bne`), `n >= 1`.
#[inline(always)]
fn spin(n: u32) {
    // SAFETY: a register-only countdown loop; it touches no memory, no
    // stack and no flags the compiler relies on across the block.
    unsafe {
        core::arch::asm!("2:", "subs {0}, #1", "bne 2b", inout(reg) n => _, options(nomem, nostack));
    }
}

/// The address of the lowest stack word that no longer holds the paint,
/// scanning upwards from `_stack_end` to `top` (exclusive).
fn lowest_used(top: usize) -> usize {
    let mut p = core::ptr::addr_of!(_stack_end) as usize;
    while p < top {
        // SAFETY: `p` is word-aligned and lies in the stack region between
        // the linker's `_stack_end` and `top` (at most `_stack_start`), which
        // is RAM owned by nothing but the stack; a volatile read of it has
        // no effect.
        let w = unsafe { core::ptr::read_volatile(p as *const u32) };
        if w != PAINT {
            return p;
        }
        p += 4;
    }
    top
}

/// Paints the free stack again, from `_stack_end` up to the stack pointer
/// (this function's frame, which is its caller's or just below it), and
/// returns that stack pointer.
#[inline(always)]
fn repaint() -> usize {
    let sp = cortex_m::register::msp::read() as usize & !3;
    let mut p = core::ptr::addr_of!(_stack_end) as usize;
    while p < sp {
        // SAFETY: every word from `_stack_end` up to the current stack
        // pointer is free stack (below the deepest live frame); no interrupt
        // is enabled that could be using it. The writes are volatile so that
        // they stay a plain loop of stores and do not call out to a function
        // whose frame would lie in the region painted.
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
    sp
}

/// Bytes one controller step uses below its caller's stack pointer: paint
/// the free stack again, take one step, and see how deep it reached.
#[inline(never)]
fn step_stack(lp: &PaperLoop) -> usize {
    let mut state = lp.state;
    let r = omnictrl_core::reference::Trajectory::eval(&lp.reference, 0.0);
    let sp = repaint();
    let out = control(&lp.ctrl, &mut state, 0.0, &lp.q, &lp.v, &r, omnictrl_firmware::DT);
    core::hint::black_box(&out);
    sp - lowest_used(sp)
}

/// The tick counts of the run.
struct Timing {
    /// One controller step.
    control: Stats,
    /// One period, from one step's start to the next's.
    period: Stats,
    /// The DWT cycle counter around one controller step.
    cycles: Stats,
}

/// The paper's loop at `t = 0` (kept out of line, so that its temporaries
/// do not sit in the frame that holds the loop).
#[inline(never)]
fn setup() -> Option<PaperLoop> {
    PaperLoop::new().ok()
}

/// Arguments at which the libm functions are timed: below libm's threshold
/// for a tiny argument (2^-12), inside [-pi/4, pi/4], and outside it.
/// Their names are printed as given (formatting an `f32` would bring in
/// `core`'s float formatting, some 10 KB of flash).
const KERNEL_ARGS: [(f32, &str); 3] = [(1e-4, "0.0001"), (0.5, "0.5"), (1.5, "1.5")];

/// The libm functions the step calls (`sincosf`: the heading and the two
/// barriers' terms of each axis; `expf`: the RBF basis; `sqrtf`: the
/// differentiator), one call timed at each of
/// [`KERNEL_ARGS`] (`expf` of the argument's negative): name and ticks.
fn kernels() -> [(&'static str, [u32; 3]); 3] {
    type Kernel = fn(f32) -> f32;
    let sincosf: Kernel = |x| {
        let (s, c) = libm::sincosf(x);
        s + c
    };
    let list: [(&'static str, Kernel); 3] =
        [("sincosf", sincosf), ("expf", |x| libm::expf(-x)), ("sqrtf", libm::sqrtf)];
    list.map(|(name, f)| {
        let ticks = KERNEL_ARGS.map(|(x, _)| {
            let x = core::hint::black_box(x);
            let a = now();
            let y = f(x);
            let b = now();
            core::hint::black_box(y);
            elapsed(a, b)
        });
        (name, ticks)
    })
}

/// The run, every controller step timed.
#[inline(never)]
fn closed_loop(lp: &mut PaperLoop, timing: &mut Timing) -> Record {
    let mut last: Option<u32> = None;
    run(lp, |c, s, t, q, v, r, dt| {
        let c0 = DWT::cycle_count();
        let a = now();
        let out = control(c, s, t, q, v, r, dt);
        let b = now();
        let c1 = DWT::cycle_count();
        timing.control.add(elapsed(a, b));
        timing.cycles.add(c1.wrapping_sub(c0));
        if let Some(l) = last {
            timing.period.add(elapsed(l, a));
        }
        last = Some(a);
        out
    })
}

/// Bytes the construction of the controller and its state uses below its
/// caller's stack pointer, measured as [`step_stack`] does.
#[inline(never)]
fn construction_stack() -> usize {
    let init = Initial::paper();
    let r = omnictrl_core::reference::Trajectory::eval(&Sinusoid::<f32>::paper(), 0.0);
    let sp = repaint();
    let built = paper_controller(&init, &r);
    core::hint::black_box(&built);
    sp - lowest_used(sp)
}

fn report() -> Result<bool, core::fmt::Error> {
    let mut cp = cortex_m::Peripherals::take().ok_or(core::fmt::Error)?;
    cp.SYST.set_clock_source(SystClkSource::Core);
    cp.SYST.set_reload(SYST_MASK);
    cp.SYST.clear_current();
    cp.SYST.enable_counter();
    cp.DCB.enable_trace();
    cp.DWT.enable_cycle_counter();
    let cpacr = cp.SCB.cpacr.read();

    // Calibration: the ticks of CAL_ITERATIONS more iterations of the spin
    // loop, i.e. of 2 * CAL_ITERATIONS instructions.
    let t0 = now();
    spin(CAL_ITERATIONS);
    let t1 = now();
    spin(2 * CAL_ITERATIONS);
    let t2 = now();
    let cal = i64::from(elapsed(t1, t2)) - i64::from(elapsed(t0, t1));

    let mut bracket = Stats::new();
    for _ in 0..1000 {
        let a = now();
        let b = now();
        bracket.add(elapsed(a, b));
    }

    let top = core::ptr::addr_of!(_stack_start) as usize;
    let bottom = core::ptr::addr_of!(_stack_end) as usize;
    let s0 = now();
    let mut lp = setup().ok_or(core::fmt::Error)?;
    let setup_ticks = elapsed(s0, now());
    // From reset to here: start-up and the construction of the loop.
    let high_water_setup = top - lowest_used(top);
    let _ = repaint();
    let mut timing = Timing { control: Stats::new(), period: Stats::new(), cycles: Stats::new() };
    let rec = closed_loop(&mut lp, &mut timing);
    // The loop: this frame (which holds the loop's objects) and below.
    let high_water = top - lowest_used(top);
    let step_bytes = step_stack(&lp);
    let construction_bytes = construction_stack();

    let mut w = hio::hstdout().map_err(|()| core::fmt::Error)?;
    writeln!(w, "target thumbv7em-none-eabihf")?;
    writeln!(w, "fpu cpacr {cpacr:#010x}")?;
    write_sizes(&mut w)?;
    writeln!(w, "stack setup {high_water_setup} of {}", top - bottom)?;
    writeln!(w, "stack loop {high_water}")?;
    writeln!(w, "stack step {step_bytes}")?;
    writeln!(w, "stack construction {construction_bytes}")?;
    writeln!(w, "calibration {cal} ticks per {} instructions", 2 * CAL_ITERATIONS)?;
    let (ctl, cyc) = (&timing.control, &timing.cycles);
    for (name, s) in [("bracket", &bracket), ("control", ctl), ("period", &timing.period)] {
        writeln!(w, "ticks {name} n {} mean_milli {} min {} max {}", s.n, s.mean_milli(), s.min, s.max)?;
    }
    writeln!(w, "ticks setup {setup_ticks}")?;
    // Instructions of one step: (ticks - bracket) * instructions / ticks.
    let insns = |ticks_milli: u64| -> u64 {
        let net = ticks_milli.saturating_sub(bracket.mean_milli());
        (net * u64::from(2 * CAL_ITERATIONS)).checked_div(cal.unsigned_abs() * 1000).unwrap_or(0)
    };
    writeln!(
        w,
        "instructions control mean {} min {} max {}",
        insns(ctl.mean_milli()),
        insns(u64::from(ctl.min) * 1000),
        insns(u64::from(ctl.max) * 1000)
    )?;
    writeln!(w, "instructions period mean {}", insns(timing.period.mean_milli()))?;
    writeln!(w, "instructions setup {}", insns(u64::from(setup_ticks) * 1000))?;
    for (name, ticks) in kernels() {
        let n = ticks.map(|t| insns(u64::from(t) * 1000));
        let [x0, x1, x2] = KERNEL_ARGS.map(|(_, name)| name);
        writeln!(w, "instructions {name} at {x0} {} at {x1} {} at {x2} {}", n[0], n[1], n[2])?;
    }
    writeln!(w, "cyccnt control mean {} max {}", cyc.mean_milli() / 1000, cyc.max)?;
    rec.write(&mut w)?;
    let noise = noise_check().map_err(|_| core::fmt::Error)?;
    noise.write(&mut w)?;
    Ok(rec.violations == 0 && rec.non_finite == 0)
}

#[entry]
fn main() -> ! {
    let status = match report() {
        Ok(true) => debug::EXIT_SUCCESS,
        Ok(false) | Err(_) => debug::EXIT_FAILURE,
    };
    debug::exit(status);
    loop {
        cortex_m::asm::bkpt();
    }
}

#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    if let Ok(mut e) = hio::hstderr() {
        // Nothing more can be done if even this fails.
        let _ = writeln!(e, "panic: {info}");
    }
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::bkpt();
    }
}
