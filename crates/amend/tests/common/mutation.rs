//! Mutated copies of valid inputs, for the fuzz targets: a seed and one to eight mutations (a
//! byte overwritten, a range deleted or duplicated, a token inserted from a dictionary of
//! values that parsers get wrong, or the text cut short), read back as UTF-8 with invalid
//! sequences replaced.

use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

#[derive(Debug, Clone)]
pub enum Mutation {
    Overwrite(usize, u8),
    Delete(usize, usize),
    Duplicate(usize, usize),
    Insert(usize, usize),
    Truncate(usize),
}

/// Values and punctuation that parsers of numbers, TOML, JSON, XML and CSV get wrong.
pub const TOKENS: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "1e999",
    "-1e308",
    "5e-324",
    "0",
    "-0",
    "-1",
    "18446744073709551616",
    "[]",
    "{}",
    "[[",
    "]]",
    "\"",
    "'",
    "=",
    ",",
    ":",
    "\n",
    "\n[x]\n",
    "<",
    "/>",
    "<joint>",
    "</robot>",
    "&amp;",
    "\u{0}",
    "é",
    "true",
    "null",
    "#",
    "\\",
];

pub fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Overwrite(i, b)),
        (any::<usize>(), 1usize..64).prop_map(|(i, n)| Mutation::Delete(i, n)),
        (any::<usize>(), 1usize..64).prop_map(|(i, n)| Mutation::Duplicate(i, n)),
        (any::<usize>(), 0..TOKENS.len()).prop_map(|(i, t)| Mutation::Insert(i, t)),
        any::<usize>().prop_map(Mutation::Truncate),
    ]
}

pub fn mutate(seed: &str, mutations: &[Mutation]) -> String {
    let mut bytes = seed.as_bytes().to_vec();
    for m in mutations {
        let len = bytes.len().max(1);
        match *m {
            Mutation::Overwrite(i, b) if !bytes.is_empty() => bytes[i % len] = b,
            Mutation::Delete(i, n) if !bytes.is_empty() => {
                let start = i % len;
                let end = (start + n).min(bytes.len());
                bytes.drain(start..end);
            }
            Mutation::Duplicate(i, n) if !bytes.is_empty() => {
                let start = i % len;
                let end = (start + n).min(bytes.len());
                let copy = bytes[start..end].to_vec();
                bytes.splice(end..end, copy);
            }
            Mutation::Insert(i, t) => {
                let at = i % (bytes.len() + 1);
                bytes.splice(at..at, TOKENS[t].bytes());
            }
            Mutation::Truncate(i) => bytes.truncate(i % (bytes.len() + 1)),
            _ => {}
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

/// A mutated copy of one of `seeds`.
pub fn case(seeds: &'static [&'static str]) -> impl Strategy<Value = String> {
    (0..seeds.len(), prop::collection::vec(mutation(), 1..8))
        .prop_map(move |(s, ms)| mutate(seeds[s], &ms))
}

/// No input may take longer than this (a hang detector, not a timing: the slowest valid input
/// of any target takes milliseconds).
pub const HANG: Duration = Duration::from_secs(10);

/// Watches the input being tested: one that runs past [`HANG`] fails its case when it returns,
/// and one that never returns (a real hang) is reported, with the input, and the test process
/// ends, a watchdog thread seeing it still running at three times the bound.
struct Watchdog {
    current: std::sync::Arc<std::sync::Mutex<Option<(Instant, String)>>>,
}

impl Watchdog {
    fn start(name: &str) -> Self {
        let current: std::sync::Arc<std::sync::Mutex<Option<(Instant, String)>>> =
            Default::default();
        let watched = std::sync::Arc::downgrade(&current);
        let name = name.to_string();
        std::thread::spawn(move || {
            while let Some(current) = watched.upgrade() {
                if let Some((since, input)) = current.lock().unwrap().as_ref()
                    && since.elapsed() > 3 * HANG
                {
                    eprintln!("{name}: an input hung for {:?}: {input:?}", since.elapsed());
                    std::process::exit(101);
                }
                drop(current);
                std::thread::sleep(Duration::from_millis(500));
            }
        });
        Watchdog { current }
    }

    /// Runs `test` on `input`, and fails the case if it took longer than [`HANG`].
    fn time(
        &self,
        input: String,
        test: &impl Fn(String) -> Result<(), TestCaseError>,
    ) -> Result<(), TestCaseError> {
        *self.current.lock().unwrap() = Some((Instant::now(), input.clone()));
        let started = Instant::now();
        let result = test(input);
        *self.current.lock().unwrap() = None;
        if started.elapsed() > HANG {
            return Err(TestCaseError::fail(format!(
                "{:?} for one input (the bound is {HANG:?})",
                started.elapsed()
            )));
        }
        result
    }
}

/// Runs `test` on mutated copies of `seeds`: 256 cases (CI), `PROPTEST_CASES` cases, or, with
/// `FUZZ_SECONDS=S`, batches of fresh cases until S seconds have passed (a long campaign; the
/// count is printed). Every input is bounded in time ([`HANG`]). Panics with the (shrunk)
/// failing input.
pub fn run(
    name: &str,
    seeds: &'static [&'static str],
    test: impl Fn(String) -> Result<(), TestCaseError>,
) {
    let watchdog = Watchdog::start(name);
    let test = |input: String| watchdog.time(input, &test);
    let seconds: Option<f64> = std::env::var("FUZZ_SECONDS").ok().map(|s| {
        s.parse()
            .unwrap_or_else(|_| panic!("FUZZ_SECONDS is {s:?}, expected seconds"))
    });
    let cases: u32 = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(256);
    let config = |cases| Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    let started = Instant::now();
    let mut inputs: u64 = 0;
    let mut batch: u64 = 0;
    loop {
        let mut key = [0u8; 32];
        key[..8].copy_from_slice(&batch.to_le_bytes());
        let size = if seconds.is_some() { 1000 } else { cases };
        let mut runner =
            TestRunner::new_with_rng(config(size), TestRng::from_seed(RngAlgorithm::ChaCha, &key));
        if let Err(e) = runner.run(&case(seeds), test) {
            panic!("{name}: {e}");
        }
        inputs += u64::from(size);
        batch += 1;
        match seconds {
            Some(s) if started.elapsed() < Duration::from_secs_f64(s) => continue,
            _ => break,
        }
    }
    eprintln!(
        "{name}: {inputs} inputs in {:.1} s, every property held",
        started.elapsed().as_secs_f64()
    );
}
