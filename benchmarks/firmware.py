"""The f32 controller on a Cortex-M4F: flash, RAM, stack and instructions per step.

Builds the firmware example (``examples/firmware``) at ``opt-level = "s"``
and ``3``, runs each under QEMU (``netduinoplus2``: an STM32F405, Cortex-M4F
at 168 MHz, ``-icount shift=3``), checks that its torques, final pose and
checksum equal the host's run of the same loop bit for bit, and prints, as
Markdown tables for ``docs/embedded.md``:

- the sections of the firmware (``llvm-size``) and the code reachable from
  one controller step and from the construction of the controller and its
  state, by direct calls in the disassembly (``llvm-objdump``, ``llvm-nm``),
  grouped by crate;
- the sizes of ``Controller<f32, 16>`` and ``State<f32, 16>`` and the
  stack's high-water marks, as the firmware measured them;
- instructions per controller step (emulated instructions, not cycles) and
  per call of the libm functions it uses, and the share of a 1 kHz period
  of a 168 MHz Cortex-M4F at 1.0 and 1.5 cycles per instruction.

Usage::

    python benchmarks/firmware.py              # both optimisation levels
    python benchmarks/firmware.py --opt s      # one of them
    python benchmarks/firmware.py --record     # also into benchmarks/README.md

Needs rustup (it adds the ``thumbv7em-none-eabihf`` target and the
``llvm-tools`` component) and ``qemu-system-arm`` (``make firmware-deps``
installs it). About a minute, most of it building.

The output, headed by the date, the machine and the commit, goes to
``target/bench/firmware.txt``; with ``--record`` also into the ``firmware``
block of ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import provenance  # benchmarks/, the script's own directory

ROOT = Path(__file__).resolve().parent.parent
CRATE = ROOT / "examples" / "firmware"
TARGET = "thumbv7em-none-eabihf"
QEMU = [
    "qemu-system-arm",
    "-M",
    "netduinoplus2",
    "-display",
    "none",
    "-monitor",
    "none",
    "-serial",
    "none",
    "-semihosting-config",
    "enable=on,target=native",
    "-icount",
    "shift=3",
]
# The lines both runs print and that must agree bit for bit.
COMPARED = re.compile(r"^(tau|q_end|fnv1a|violations) ")
CLOCK_HZ = 168_000_000
RATE_HZ = 1_000
SECTIONS = (".vector_table", ".text", ".rodata", ".data", ".bss", ".uninit")
GROUPS = ("omnictrl_firmware", "omnictrl_core", "libm", "compiler_builtins", "core (panic, fmt)")
STATS = ("mean", "min", "max")
STEP = "omnictrl_firmware::control"
CONSTRUCTION = "omnictrl_firmware::paper_controller"
ROOTS = {
    "one step (`control`)": (STEP,),
    "construction (`paper_controller`)": (CONSTRUCTION,),
    "the controller (both)": (STEP, CONSTRUCTION),
}


def run(cmd: list[str], env: dict[str, str] | None = None, timeout: float = 900) -> str:
    done = subprocess.run(
        cmd, cwd=CRATE, env=env, capture_output=True, text=True, timeout=timeout, check=False
    )
    if done.returncode != 0:
        sys.stderr.write(done.stdout + done.stderr)
        raise SystemExit(f"failed ({done.returncode}): {' '.join(cmd)}")
    return done.stdout


def host_triple() -> str:
    for line in run(["rustc", "-vV"]).splitlines():
        if line.startswith("host: "):
            return line.split(": ", 1)[1]
    raise SystemExit("rustc -vV names no host")


def llvm_tool(name: str) -> str:
    sysroot = run(["rustc", "--print", "sysroot"]).strip()
    return str(Path(sysroot) / "lib" / "rustlib" / host_triple() / "bin" / name)


def compared(text: str) -> list[str]:
    return [line for line in text.splitlines() if COMPARED.match(line)]


@dataclass
class Build:
    """One optimisation level: its ELF, its output and what was read off both."""

    opt: str
    elf: Path
    output: str
    sections: dict[str, int] = field(default_factory=dict)
    reachable: dict[str, dict[str, int]] = field(default_factory=dict)
    vfp: str = ""

    def value(self, *words: str) -> list[int]:
        """The integers of the output line that starts with ``words``."""
        prefix = " ".join(words) + " "
        for line in self.output.splitlines():
            if line.startswith(prefix):
                rest = line[len(prefix) :]
                return [int(x, 0) for x in re.findall(r"0x[0-9a-f]+|\d+", rest)]
        raise SystemExit(f"opt-level {self.opt}: the firmware printed no '{prefix.strip()}'")

    def field_of(self, words: tuple[str, ...], key: str) -> int:
        line = next(x for x in self.output.splitlines() if x.startswith(" ".join(words) + " "))
        match = re.search(rf"\b{key} (\d+)", line)
        if match is None:
            raise SystemExit(f"no '{key}' in '{line}'")
        return int(match.group(1))


def build(opt: str) -> Build:
    env = dict(os.environ)
    env["CARGO_PROFILE_RELEASE_OPT_LEVEL"] = opt
    env["CARGO_TARGET_DIR"] = str(CRATE / "target" / f"opt-{opt}")
    run(["cargo", "build", "--locked", "--release", "-q"], env=env)
    elf = CRATE / "target" / f"opt-{opt}" / TARGET / "release" / "omnictrl-firmware"
    output = run([*QEMU, "-kernel", str(elf)], timeout=600)
    return Build(opt=opt, elf=elf, output=output)


def read_sections(b: Build) -> None:
    text = run([llvm_tool("llvm-size"), "-A", str(b.elf)])
    for line in text.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0] in SECTIONS:
            b.sections[parts[0]] = int(parts[1])


def group_of(name: str) -> str:
    for crate in ("omnictrl_firmware", "omnictrl_core", "libm", "compiler_builtins", "cortex_m"):
        if crate in name:
            return crate
    if name.startswith("__aeabi_") or name in ("fminf", "fmaxf", "memcpy", "memset"):
        return "compiler_builtins"
    return "core (panic, fmt)"


def read_reachable(b: Build, roots: dict[str, tuple[str, ...]]) -> None:
    """Bytes of the functions reachable from each root by direct calls and
    tail calls (``bl``, ``b``), grouped by crate."""
    symbols: dict[int, tuple[int, str]] = {}
    for line in run([llvm_tool("llvm-nm"), "-S", "-C", "--defined-only", str(b.elf)]).splitlines():
        parts = line.split(maxsplit=3)
        if len(parts) == 4 and parts[2] in "tT":
            symbols[int(parts[0], 16) & ~1] = (int(parts[1], 16), parts[3])
    starts = sorted(symbols)
    calls: dict[int, set[int]] = {a: set() for a in starts}
    current = None
    disassembly = run([llvm_tool("llvm-objdump"), "-d", "--no-show-raw-insn", str(b.elf)])
    step = re.compile(r"^[0-9a-f]+ <_ZN17omnictrl_firmware7control17h[0-9a-f]{16}E>:$")
    in_step, vfp, all_insns = False, 0, 0
    for line in disassembly.splitlines():
        head = re.match(r"^([0-9a-f]+) <.+>:$", line)
        if head:
            current = int(head.group(1), 16)
            in_step = bool(step.match(line))
            continue
        insn = re.match(r"^\s+[0-9a-f]+:\s+(\S+)", line)
        if in_step and insn:
            all_insns += 1
            vfp += insn.group(1).startswith("v")
        branch = re.search(r"\s(?:bl|b|b\.w)\s+0x([0-9a-f]+)\b", line)
        if branch and current in calls:
            dest = int(branch.group(1), 16)
            if dest in symbols and dest != current:
                calls[current].add(dest)
    b.vfp = f"{vfp} of {all_insns}"
    for label, names in roots.items():
        found = [a for a, (_, n) in symbols.items() if re.sub(r"::h[0-9a-f]{16}$", "", n) in names]
        if len(found) != len(names):
            raise SystemExit(f"opt-level {b.opt}: not all of {names} found")
        seen, todo = set(found), list(found)
        while todo:
            for dest in calls.get(todo.pop(), ()):
                if dest not in seen:
                    seen.add(dest)
                    todo.append(dest)
        groups: dict[str, int] = {}
        for a in seen:
            size, name = symbols[a]
            groups[group_of(name)] = groups.get(group_of(name), 0) + size
        b.reachable[label] = groups


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def row(what: str, builds: list[Build], cell) -> list[str]:
    return [what] + [str(cell(b)) for b in builds]


def report(builds: list[Build], host: str) -> None:
    rustc = run(["rustc", "-V"]).strip()
    qemu = run(["qemu-system-arm", "--version"]).splitlines()[0]
    lock = (CRATE / "Cargo.lock").read_text()
    versions = dict(re.findall(r'name = "([\w-]+)"\nversion = "([^"]+)"', lock))
    print(f"toolchain: {rustc}; {qemu}")
    print(
        f"crates: cortex-m-rt {versions.get('cortex-m-rt')}, libm {versions.get('libm')}; "
        "profile: lto = true, codegen-units = 1, panic = abort (the target's)"
    )
    print(f"host for the comparison: {host}, dev profile")
    print()
    cols = [f'opt-level "{b.opt}"' if b.opt == "s" else f"opt-level {b.opt}" for b in builds]

    def total(b: Build, names: tuple[str, ...]) -> int:
        return sum(b.sections.get(s, 0) for s in names)

    rows = [row(f"`{s}`", builds, lambda b, s=s: b.sections.get(s, 0)) for s in SECTIONS]
    flash = (".vector_table", ".text", ".rodata", ".data")
    rows.append(row("flash (vector table, text, rodata, data)", builds, lambda b: total(b, flash)))
    ram = (".data", ".bss", ".uninit")
    rows.append(row("static RAM (data, bss, uninit)", builds, lambda b: total(b, ram)))
    print("Sections of the whole firmware, bytes:\n")
    print(table(["section", *cols], rows))
    print()

    rows = []
    for label in builds[0].reachable:
        for g in GROUPS:
            if any(b.reachable[label].get(g, 0) for b in builds):
                rows.append(
                    row(label, builds, lambda b, g=g, label=label: b.reachable[label].get(g, 0))
                )
                rows[-1].insert(1, f"`{g}`")
        rows.append(
            row(label, builds, lambda b, label=label: f"**{sum(b.reachable[label].values())}**")
        )
        rows[-1].insert(1, "**total**")
    print("Code reachable by direct calls, bytes of `.text`:\n")
    print(table(["from", "crate", *cols], rows))
    print()

    names = ("Controller<f32,16>", "State<f32,16>", "StepOutput<f32>", "Plant<f32>", "PaperLoop")
    notes = {"Plant<f32>": " (the simulated robot)", "PaperLoop": " (the loop's objects)"}
    rows = [
        row(f"`{n}`{notes.get(n, '')}", builds, lambda b, n=n: b.value("size", n)[-1])
        for n in names
    ]
    for what, key in (
        ("stack, reset to the end of construction", "setup"),
        ("stack, during the loop (from the top)", "loop"),
        ("stack of one step (below its caller)", "step"),
        ("stack of the construction (below its caller)", "construction"),
    ):
        rows.append(row(what, builds, lambda b, key=key: b.value("stack", key)[0]))
    region = builds[0].value("stack", "setup")[1]
    print(f"RAM, bytes (`size_of` on the target; stack painted, of {region} bytes):\n")
    print(table(["what", *cols], rows))
    print()

    control = ("instructions", "control")
    rows = [
        row(f"controller step, {k}", builds, lambda b, k=k: b.field_of(control, k)) for k in STATS
    ]
    period = ("instructions", "period")
    rows.append(
        row(
            "period (step, reference, plant RK4), mean",
            builds,
            lambda b: b.field_of(period, "mean"),
        )
    )
    rows.append(
        row(
            "construction (plant, controller)",
            builds,
            lambda b: b.value("instructions", "setup")[0],
        )
    )
    for fn in ("sincosf", "expf", "sqrtf"):
        line = next(x for x in builds[0].output.splitlines() if x.startswith(f"instructions {fn} "))
        args = re.findall(r"at (\S+)", line)
        label = "expf(-x)" if fn == "expf" else f"{fn}(x)"

        def call(b: Build, fn: str = fn) -> str:
            line = next(x for x in b.output.splitlines() if x.startswith(f"instructions {fn} "))
            return " / ".join(re.findall(r"at \S+ (\d+)", line))

        rows.append(row(f"one `{label}` call, x = {' / '.join(args)}", builds, call))
    rows.append(row("VFP instructions in the code of `control` (of all)", builds, lambda b: b.vfp))
    steps = builds[0].value("ticks", "control")[0]
    cal = builds[0].value("calibration")
    print(
        f"Instructions (emulated, QEMU -icount; SysTick {cal[0]} ticks per {cal[1]} "
        f"instructions; over {steps} steps):\n"
    )
    print(table(["what", *cols], rows))
    print()

    budget = CLOCK_HZ // RATE_HZ
    rows = []
    for what in ("mean", "max"):
        for cpi in (1.0, 1.5):
            rows.append(
                row(
                    f"step {what}, {cpi:.1f} cycles per instruction",
                    builds,
                    lambda b, w=what, c=cpi: f"{b.field_of(control, w) * c / budget:.1%}",
                )
            )
    mhz = CLOCK_HZ // 1_000_000
    print(f"Share of a {RATE_HZ} Hz period at {mhz} MHz ({budget} cycles):\n")
    print(table(["what", *cols], rows))
    print()
    fpu = builds[0].value("fpu", "cpacr")[0]
    cyc = builds[0].value("cyccnt", "control")[0]
    print(f"FPU: CPACR = {fpu:#010x} (CP10, CP11 full access: enabled)")
    print(f"DWT CYCCNT around the step under QEMU: {cyc} (not emulated)")


def main() -> None:
    """Command-line entry point: build, check, measure, print and keep the tables."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--opt", action="append", choices=["s", "3"], help="opt-level (repeatable)")
    provenance.run_recorded("firmware", parser, _run, markdown=True)


def _run(args: argparse.Namespace) -> None:
    """Build the firmware at each opt-level, check it against the host, print the tables."""
    opts = args.opt or ["s", "3"]
    subprocess.run(["rustup", "target", "add", TARGET], check=True, capture_output=True)
    subprocess.run(["rustup", "component", "add", "llvm-tools"], check=True, capture_output=True)
    host = host_triple()
    reference = compared(run(["cargo", "run", "--locked", "-q", "--target", host]))
    if not any(line.startswith("fnv1a ") for line in reference):
        raise SystemExit("the host run printed no checksum")
    builds = []
    for opt in opts:
        b = build(opt)
        if compared(b.output) != reference:
            raise SystemExit(f"opt-level {opt}: the target's torques differ from the host's")
        read_sections(b)
        read_reachable(b, ROOTS)
        builds.append(b)
    print(f"target and host agree bit for bit at every opt-level ({', '.join(opts)})")
    report(builds, host)


if __name__ == "__main__":
    main()
