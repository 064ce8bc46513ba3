//! The result store: finished simulations kept on disk under a key derived from their full
//! configuration, so that a killed run restarted with the same command recomputes nothing that
//! finished.
//!
//! The key is the SHA-256 of the configuration's canonical JSON (fields in declaration order, maps
//! ordered, floats in shortest round-trip form), truncated to 16 bytes. Writes go to a temporary
//! file that is renamed into place, so a kill never leaves a half-written result.

use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;
use sha2::{Digest, Sha256};

use crate::error::{Context, Result};

/// A directory of results keyed by configuration.
#[derive(Clone, Debug)]
pub struct Store {
    root: PathBuf,
}

impl Store {
    /// Opens (creating) the store at `root`, checking that it is writable before any work starts.
    pub fn open(root: &Path) -> Result<Self> {
        std::fs::create_dir_all(root)
            .with_context(|| format!("cannot create the output directory {}", root.display()))?;
        let probe = root.join(".write-probe");
        std::fs::write(&probe, b"ok")
            .with_context(|| format!("the output directory {} is not writable", root.display()))?;
        std::fs::remove_file(&probe).ok();
        Ok(Self { root: root.to_path_buf() })
    }

    /// The key of a configuration: 32 hex digits of the SHA-256 of its canonical JSON.
    pub fn key_of<T: Serialize>(config: &T) -> Result<String> {
        let bytes =
            serde_json::to_vec(config).context("serialising a configuration for its key")?;
        let digest = Sha256::digest(&bytes);
        Ok(digest.iter().take(16).map(|b| format!("{b:02x}")).collect())
    }

    /// The directory that holds the result with this key (created on demand by [`Store::put`]).
    pub fn dir(&self, key: &str) -> PathBuf {
        self.root.join(key)
    }

    /// Whether a result finished under this key.
    pub fn contains(&self, key: &str) -> bool {
        self.dir(key).join("result.json").is_file()
    }

    /// Forgets every stored result (`--fresh`).
    pub fn clear(&self) -> Result<()> {
        std::fs::remove_dir_all(&self.root)
            .with_context(|| format!("removing {}", self.root.display()))?;
        std::fs::create_dir_all(&self.root)
            .with_context(|| format!("creating {}", self.root.display()))?;
        Ok(())
    }

    /// A stored result, if one finished under this key.
    pub fn get<T: DeserializeOwned>(&self, key: &str) -> Result<Option<T>> {
        let path = self.dir(key).join("result.json");
        match std::fs::read(&path) {
            Ok(bytes) => serde_json::from_slice(&bytes)
                .map(Some)
                .with_context(|| format!("reading the stored result {}", path.display())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(e).with_context(|| format!("reading {}", path.display())),
        }
    }

    /// Stores a finished result atomically; returns its path.
    pub fn put<T: Serialize>(&self, key: &str, value: &T) -> Result<PathBuf> {
        let dir = self.dir(key);
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = dir.join("result.json");
        let tmp = dir.join("result.json.tmp");
        let bytes = serde_json::to_vec_pretty(value).context("serialising a result")?;
        std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, &path)
            .with_context(|| format!("renaming into {}", path.display()))?;
        Ok(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type TestResult = std::result::Result<(), Box<dyn std::error::Error>>;

    #[derive(Serialize, serde::Deserialize, PartialEq, Debug)]
    struct Config {
        friction: f64,
        seed: u64,
    }

    #[test]
    fn keys_follow_the_configuration_and_results_round_trip() -> TestResult {
        let a = Store::key_of(&Config { friction: 0.5, seed: 1 })?;
        let b = Store::key_of(&Config { friction: 0.5, seed: 2 })?;
        assert_ne!(a, b);
        assert_eq!(a, Store::key_of(&Config { friction: 0.5, seed: 1 })?);
        assert_eq!(a.len(), 32);
        let dir = std::env::temp_dir().join(format!("xtask-store-{}", std::process::id()));
        let store = Store::open(&dir)?;
        assert_eq!(store.get::<Config>(&a)?, None);
        store.put(&a, &Config { friction: 0.5, seed: 1 })?;
        assert_eq!(store.get::<Config>(&a)?, Some(Config { friction: 0.5, seed: 1 }));
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }

    #[test]
    fn stored_floats_read_back_to_the_bit() -> TestResult {
        // A result read from the store must equal the one computed, or a rerun that reuses
        // stored piles would analyse slightly different numbers than the run that made them.
        // serde_json's default float parser misreads about one value in ten by an ulp; the
        // workspace enables `float_roundtrip`.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let values: Vec<f64> = (0..10_000)
            .map(|_| rng.random::<f64>() * 10f64.powi(rng.random_range(-6..3)))
            .collect();
        let back: Vec<f64> = serde_json::from_slice(&serde_json::to_vec(&values)?)?;
        let differing =
            values.iter().zip(&back).filter(|(a, b)| a.to_bits() != b.to_bits()).count();
        assert_eq!(differing, 0, "{differing} of {} values changed on the way back", values.len());
        Ok(())
    }
}
