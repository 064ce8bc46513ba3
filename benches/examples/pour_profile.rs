//! A profiling driver for the pour decks (not a benchmark: no timing targets here).
//!
//! `cargo run --release -p dem-benches --example pour_profile -- [--clumps] N WARM STEPS [THREADS]`
//! builds the deck with `N` bodies, runs `WARM` steps (or reads them from a checkpoint cached in
//! the system's temporary directory, keyed by the arguments), then runs `STEPS` more and prints
//! the wall time, the phase times and a hash of the final state's bits. The hash lets an
//! optimisation that must not change results be checked bit for bit; the cached warm-up lets
//! `valgrind --tool=callgrind` look at a dense pile without simulating the pour under it.

use std::time::Instant;

use dem_contact::{ContactLaw, LawVisitor};
use dem_integrator::{decks, with_threads};

struct Profile {
    n: u64,
    clumps: bool,
    warm: u64,
    steps: u64,
}

impl LawVisitor for Profile {
    type Output = Result<(), String>;
    fn visit<L: ContactLaw + 'static>(self, law: L) -> Result<(), String> {
        let mut world =
            decks::pour_deck(law, self.n, self.clumps, 32_452_867).map_err(|e| e.to_string())?;
        let kind = if self.clumps { "clumps" } else { "spheres" };
        let cache = std::env::temp_dir().join(format!("pour-{kind}-{}-{}.cbor", self.n, self.warm));
        if self.warm > 0 {
            match std::fs::File::open(&cache) {
                Ok(file) => world
                    .read_checkpoint(std::io::BufReader::new(file), &cache.display().to_string())
                    .map_err(|e| e.to_string())?,
                Err(_) => {
                    world.run(self.warm).map_err(|e| e.to_string())?;
                    let file = std::fs::File::create(&cache).map_err(|e| e.to_string())?;
                    world
                        .write_checkpoint(
                            std::io::BufWriter::new(file),
                            &cache.display().to_string(),
                        )
                        .map_err(|e| e.to_string())?;
                }
            }
        }
        let start = Instant::now();
        world.run(self.steps).map_err(|e| e.to_string())?;
        let wall = start.elapsed().as_secs_f64();
        println!(
            "{kind} n={} spheres={} warm={} steps={} wall_s={wall:.3} pairs={} contacts={} rebuilds={} hash={:016x}",
            self.n,
            world.sphere_count(),
            self.warm,
            self.steps,
            world.neighbour_pairs(),
            world.contacts(),
            world.rebuilds(),
            world.state_hash()
        );
        println!("{:?}", world.timings());
        Ok(())
    }
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let clumps = args.first().is_some_and(|a| a == "--clumps");
    if clumps {
        args.remove(0);
    }
    let number = |k: usize, default: u64| -> u64 {
        args.get(k).map_or(Some(default), |a| a.parse().ok()).unwrap_or_else(|| {
            eprintln!("usage: pour_profile [--clumps] N WARM STEPS [THREADS]");
            std::process::exit(2)
        })
    };
    let profile =
        Profile { n: number(0, 20_000), clumps, warm: number(1, 0), steps: number(2, 1000) };
    let threads = number(3, 1) as usize;
    let result = with_threads(threads, || decks::pour_law().dispatch(profile));
    match result {
        Ok(Ok(Ok(()))) => {}
        Ok(Ok(Err(e))) => {
            eprintln!("{e}");
            std::process::exit(1)
        }
        Ok(Err(e)) => {
            eprintln!("{e}");
            std::process::exit(1)
        }
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1)
        }
    }
}
