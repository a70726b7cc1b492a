//! The targets on stable, as ordinary tests: every input of
//! `corpus/<target>/` (kept by the fuzzer, minimised) and of
//! `regressions/<target>/` (each input that once failed), then seeded random
//! inputs and seeded mutations of the corpus (`FUZZ_REPLAY_RANDOM` of each,
//! default 2000): a short fuzzing run without libFuzzer.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

/// A small deterministic generator (xorshift64*).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn inputs(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut files: Vec<PathBuf> =
        entries.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_file() && !is_readme(p)).collect();
    files.sort();
    files.into_iter().map(|p| (p.clone(), std::fs::read(&p).unwrap())).collect()
}

fn is_readme(p: &Path) -> bool {
    p.file_name().is_some_and(|n| n.to_string_lossy().ends_with(".md"))
}

/// Runs `target` on `data`; on a panic saves the input and fails naming it.
fn check(name: &str, what: &str, target: fn(&[u8]), data: &[u8]) {
    if catch_unwind(AssertUnwindSafe(|| target(data))).is_err() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("artifacts").join(name);
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join(format!("replay-{:016x}", fnv(data)));
        std::fs::write(&file, data).unwrap();
        panic!("target {name} failed on {what}; input saved as {}", file.display());
    }
}

fn fnv(data: &[u8]) -> u64 {
    data.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3))
}

fn mutate(rng: &mut Rng, seed: &[u8]) -> Vec<u8> {
    let mut d = seed.to_vec();
    for _ in 0..1 + rng.below(8) {
        match rng.below(5) {
            0 if !d.is_empty() => {
                let i = rng.below(d.len());
                d[i] ^= 1 << rng.below(8);
            }
            1 if !d.is_empty() => {
                let i = rng.below(d.len());
                d[i] = rng.next() as u8;
            }
            2 => {
                let i = rng.below(d.len() + 1);
                d.insert(i, rng.next() as u8);
            }
            3 if !d.is_empty() => {
                let i = rng.below(d.len());
                d.truncate(i);
            }
            _ if !d.is_empty() => {
                let (i, len) = (rng.below(d.len()), 1 + rng.below(16));
                let chunk: Vec<u8> = d[i..(i + len).min(d.len())].to_vec();
                let j = rng.below(d.len() + 1);
                d.splice(j..j, chunk);
            }
            _ => d.push(rng.next() as u8),
        }
    }
    d
}

fn replay(name: &str, target: fn(&[u8])) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut seeds = Vec::new();
    for dir in ["corpus", "regressions"] {
        for (path, data) in inputs(&root.join(dir).join(name)) {
            check(name, &path.display().to_string(), target, &data);
            seeds.push(data);
        }
    }
    let n: usize = std::env::var("FUZZ_REPLAY_RANDOM").ok().and_then(|s| s.parse().ok()).unwrap_or(2000);
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15 ^ fnv(name.as_bytes()));
    for k in 0..n {
        let len = rng.below(600);
        let data: Vec<u8> = (0..len).map(|_| rng.next() as u8).collect();
        check(name, &format!("random input {k}"), target, &data);
        if !seeds.is_empty() {
            let seed = &seeds[rng.below(seeds.len())];
            check(name, &format!("mutated input {k}"), target, &mutate(&mut rng, seed));
        }
    }
}

#[test]
fn controller_step() {
    replay("controller_step", crate::controller_step::run);
}

#[test]
fn controller_new() {
    replay("controller_new", crate::controller_new::run);
}

#[test]
fn ffi_init() {
    replay("ffi_init", crate::ffi_init::run);
}
