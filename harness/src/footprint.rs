//! The governor's footprint, measured deterministically (README "Embedded"):
//!
//! - instructions per `Governor::step`: callgrind (valgrind) counting only inside
//!   [`uav_erg_footprint_step`] (`--toggle-collect`) over the paper flight on the ideal
//!   plant, divided by the number of steps. Instruction counts do not drift with the
//!   machine's speed;
//! - code size: the size of the [`uav_erg_footprint_step`] symbol (the step with
//!   everything it inlines) and of the functions it calls, from `nm` and `objdump`;
//! - stack: the deepest stack byte the step writes, over every 10th step of the same
//!   flight: a painted stack (x86-64: 16 KiB below the stack pointer filled with 0xA5
//!   before the call, scanned after it).
//!
//! `uav-erg bench` runs [`measure`] on its own executable, which runs the hidden
//! subcommand `uav-erg footprint-probe` (the flight, [`probe`]) under valgrind.

use serde::Serialize;
use std::hint::black_box;
use std::path::Path;
use std::process::Command;
use uav_erg::design::Design;
use uav_erg::erg::{Governor, Reference, StepOutput};
use uav_erg::model::{IdealPlant, Plant, State};
use uav_erg::scenario::Scenario;
use uav_erg::sim::saturate;

/// The step as its own function: the symbol callgrind counts in and whose size is the
/// step's code.
#[no_mangle]
#[inline(never)]
pub fn uav_erg_footprint_step(
    gov: &mut Governor,
    design: &Design,
    x: &State,
    reference: &Reference,
) -> StepOutput {
    gov.step(design, x, reference)
}

/// The measured figures (`report.json`'s `footprint`).
#[derive(Debug, Clone, Serialize)]
pub struct Footprint {
    /// Instructions per step, mean over the paper flight (callgrind `Ir`).
    pub step_instructions: f64,
    /// Steps counted.
    pub steps: u64,
    /// Bytes of the step's own code (the `uav_erg_footprint_step` symbol).
    pub step_code_bytes: u64,
    /// The out-of-line functions the step calls and their sizes in bytes (null for a
    /// shared library's function, e.g. glibc's `atan2`, and for an indirect call).
    pub step_callees: Vec<(String, Option<u64>)>,
    /// step_code_bytes plus the sizes of the callees in the executable.
    pub step_code_bytes_with_callees: u64,
    /// The deepest stack use of one step (bytes, including the return address), max
    /// over every 10th step of the flight; null off x86-64.
    pub step_stack_bytes: Option<u64>,
    /// valgrind's version.
    pub valgrind: String,
}

/// The paper flight with every step through [`uav_erg_footprint_step`]; with `stack`,
/// the stack use of every 10th step too (the largest is returned).
pub fn probe(stack: bool) -> Result<(u64, Option<u64>), uav_erg::ParamError> {
    let s = Scenario::paper();
    let d = Design::new(&s.params())?;
    let mut plant = IdealPlant::new(&d.params.vehicle, s.initial_state(), s.sim.plant_step_s);
    let mut gov = Governor::new(&d, &plant.state(), None)?;
    let (dt, lim) = (d.params.erg.erg_step, d.params.limits);
    let n = (s.duration_s / dt).round() as u64;
    let mut deepest = None;
    for k in 0..=n {
        let x = plant.state();
        let r = s.reference_at(k as f64 * dt);
        let out = if stack && k % 10 == 0 {
            match stack_use(&mut gov, &d, &x, &r) {
                Some((out, bytes)) => {
                    deepest = Some(deepest.map_or(bytes, |b: u64| b.max(bytes)));
                    out
                }
                None => uav_erg_footprint_step(&mut gov, &d, &x, &r),
            }
        } else {
            uav_erg_footprint_step(black_box(&mut gov), black_box(&d), &x, &r)
        };
        if k < n {
            plant.advance(
                &saturate(out.thrust, out.torque, lim.t_max, lim.tau_max),
                dt,
            );
        }
    }
    Ok((n + 1, deepest))
}

/// One step with the stack below it painted, and the bytes it used.
#[cfg(target_arch = "x86_64")]
#[inline(never)]
fn stack_use(
    gov: &mut Governor,
    d: &Design,
    x: &State,
    r: &Reference,
) -> Option<(StepOutput, u64)> {
    const PAINT: usize = 16 * 1024;
    const GAP: usize = 64; // left unpainted just below this frame
    let sp: usize;
    // SAFETY: reads the stack pointer.
    unsafe {
        std::arch::asm!("mov {}, rsp", out(reg) sp, options(nomem, nostack, preserves_flags))
    };
    let lo = sp - PAINT;
    // SAFETY: [lo, sp - GAP) is free stack below this frame (the probe runs on a thread
    // with a 1 MiB stack, so it is mapped); nothing lives there until the call below.
    unsafe {
        std::arch::asm!(
            "rep stosb",
            inout("rdi") lo => _,
            inout("rcx") PAINT - GAP => _,
            in("al") 0xA5u8,
            options(nostack, preserves_flags)
        )
    };
    let out = uav_erg_footprint_step(black_box(gov), black_box(d), black_box(x), black_box(r));
    let mut deepest = sp - GAP;
    for a in lo..sp - GAP {
        // SAFETY: the same mapped stack region, read back byte by byte.
        if unsafe { std::ptr::read_volatile(a as *const u8) } != 0xA5 {
            deepest = a;
            break;
        }
    }
    if deepest == lo {
        return None; // the step went below the painted region: no figure
    }
    Some((out, (sp - deepest) as u64))
}

#[cfg(not(target_arch = "x86_64"))]
fn stack_use(_: &mut Governor, _: &Design, _: &State, _: &Reference) -> Option<(StepOutput, u64)> {
    None
}

/// Run the probe in a thread with a known (1 MiB) stack.
pub fn probe_on_thread(stack: bool) -> Result<(u64, Option<u64>), uav_erg::ParamError> {
    std::thread::Builder::new()
        .stack_size(1 << 20)
        .spawn(move || probe(stack))
        .expect("spawn the probe thread")
        .join()
        .expect("the probe thread")
}

fn run(cmd: &mut Command) -> Result<String, String> {
    let out = cmd.output().map_err(|e| format!("{cmd:?}: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "{cmd:?}: {}",
            String::from_utf8_lossy(&out.stderr)
                .lines()
                .last()
                .unwrap_or("")
        ));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Symbol sizes of `exe` by name (`nm -S -C`).
fn symbol_sizes(exe: &Path) -> Result<Vec<(String, u64)>, String> {
    let text = run(Command::new("nm")
        .args(["-S", "-C", "--defined-only"])
        .arg(exe))?;
    Ok(text
        .lines()
        .filter_map(|l| {
            let mut f = l.splitn(4, ' ');
            let (_addr, size, _kind, name) = (f.next()?, f.next()?, f.next()?, f.next()?);
            Some((name.to_string(), u64::from_str_radix(size, 16).ok()?))
        })
        .collect())
}

/// Measure the footprint with `exe` (a `uav-erg` executable). Errors name the tool
/// that is missing or failed (valgrind, nm, objdump).
pub fn measure(exe: &Path) -> Result<Footprint, String> {
    let valgrind = run(Command::new("valgrind").arg("--version"))?
        .trim()
        .to_string();
    let dir = std::env::temp_dir().join(format!("uav-erg-footprint-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let out_file = dir.join("callgrind.out");
    let probe_out = run(Command::new("valgrind")
        .args([
            "--tool=callgrind",
            "--toggle-collect=uav_erg_footprint_step",
        ])
        .arg(format!("--callgrind-out-file={}", out_file.display()))
        .arg(exe)
        .arg("footprint-probe"))?;
    let steps: u64 = probe_out
        .lines()
        .find_map(|l| l.strip_prefix("steps "))
        .and_then(|s| s.trim().parse().ok())
        .ok_or_else(|| format!("footprint-probe printed no step count: {probe_out}"))?;
    let cg =
        std::fs::read_to_string(&out_file).map_err(|e| format!("{}: {e}", out_file.display()))?;
    let _ = std::fs::remove_dir_all(&dir);
    let total: u64 = cg
        .lines()
        .find_map(|l| {
            l.strip_prefix("totals:")
                .or_else(|| l.strip_prefix("summary:"))
        })
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .ok_or("no totals in the callgrind output")?;

    let sizes = symbol_sizes(exe)?;
    let size_of = |name: &str| sizes.iter().find(|(n, _)| n == name).map(|(_, s)| *s);
    let step_code_bytes =
        size_of("uav_erg_footprint_step").ok_or("no uav_erg_footprint_step symbol (stripped?)")?;
    let asm = run(Command::new("objdump")
        .args([
            "-d",
            "-C",
            "--no-show-raw-insn",
            "--disassemble=uav_erg_footprint_step",
        ])
        .arg(exe))?;
    let mut step_callees: Vec<(String, Option<u64>)> = Vec::new();
    for l in asm
        .lines()
        .filter(|l| l.contains("call") || l.contains("jmp"))
    {
        let Some(target) = l.split('<').nth(1).and_then(|s| s.split('>').next()) else {
            continue;
        };
        let (name, size) = if let Some((f, _)) = target.split_once('@') {
            (format!("{f} (shared library)"), None)
        } else if target.starts_with("_DYNAMIC") || l.contains("call   *") {
            ("indirect call through the GOT".to_string(), None)
        } else {
            let f = target.split('+').next().unwrap_or(target);
            (f.to_string(), size_of(f))
        };
        if name == "uav_erg_footprint_step" || step_callees.iter().any(|(n, _)| *n == name) {
            continue;
        }
        step_callees.push((name, size));
    }
    let (_, stack) = probe_on_thread(true).map_err(|e| e.to_string())?;
    Ok(Footprint {
        step_instructions: total as f64 / steps as f64,
        steps,
        step_code_bytes,
        step_code_bytes_with_callees: step_code_bytes
            + step_callees.iter().filter_map(|(_, s)| *s).sum::<u64>(),
        step_callees,
        step_stack_bytes: stack,
        valgrind,
    })
}
