//! Recording files that are never overwritten: every run writes a new file next to
//! `record.path`, named `<stem>-<UTC time>.<ext>` (a `-N` counter appended when that name
//! is taken), created with `O_EXCL`; before it is created the oldest recordings of the same
//! `record.path` are deleted so that at most `keep` remain (the new one included) and,
//! with a byte budget, the old ones together stay within it — a restart loop cannot fill the
//! disk, and the recording of the crash before a restart survives.
//!
//! Only files named like this module names them are counted or deleted; `record.path`
//! itself (a recording of an older motiond) is never touched.

use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

pub use motiond_config::record_files::{parts, recordings};

/// `YYYYMMDDTHHMMSSZ` of `t` (UTC). Civil date from days since 1970-01-01 by Howard
/// Hinnant's `civil_from_days` (public domain): twelve lines, against a date crate for one
/// file name.
pub fn utc_stamp(t: SystemTime) -> String {
    let secs = t
        .duration_since(SystemTime::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}{m:02}{d:02}T{:02}{:02}{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// Create the new recording (never over an existing file), then delete the oldest others
/// (see `prune`). The new file and its path.
pub fn create(
    base: &Path,
    keep: u32,
    max_bytes: u64,
    now: SystemTime,
) -> std::io::Result<(File, PathBuf)> {
    let (stem, ext) = parts(base);
    let dir = base.parent().unwrap_or(Path::new(""));
    let stamp = utc_stamp(now);
    for n in 0u32..1000 {
        let name = match n {
            0 => format!("{stem}-{stamp}.{ext}"),
            n => format!("{stem}-{stamp}-{n}.{ext}"),
        };
        let path = dir.join(name);
        match OpenOptions::new().write(true).create_new(true).open(&path) {
            Ok(f) => {
                prune(base, &path, keep, max_bytes)?;
                return Ok((f, path));
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::AlreadyExists,
        "1000 recordings in the same second",
    ))
}

/// Delete the oldest recordings of `base` other than `new` so that `keep - 1` remain and
/// (with `max_bytes > 0`) they total at most `max_bytes`.
fn prune(base: &Path, new: &Path, keep: u32, max_bytes: u64) -> std::io::Result<()> {
    let mut old = recordings(base)?;
    old.retain(|(p, _)| p != new);
    let room = keep.max(1) as usize - 1;
    let mut total: u64 = old.iter().map(|(_, n)| n).sum();
    let mut count = old.len();
    for (path, size) in &old {
        let over_bytes = max_bytes > 0 && total > max_bytes;
        if count <= room && !over_bytes {
            break;
        }
        match std::fs::remove_file(path) {
            Ok(()) => {
                tracing::info!(path = %path.display(), bytes = size, "old recording deleted (record.keep / record.max_total_mb)")
            }
            Err(e) => {
                tracing::warn!(path = %path.display(), error = %e, "cannot delete an old recording")
            }
        }
        count -= 1;
        total = total.saturating_sub(*size);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use motiond_config::record_files::is_recording;
    use std::time::Duration;

    #[test]
    fn stamps_are_utc_civil_time() {
        let t = SystemTime::UNIX_EPOCH + Duration::from_secs(1_797_538_500);
        assert_eq!(utc_stamp(t), "20261217T201500Z");
        assert_eq!(utc_stamp(SystemTime::UNIX_EPOCH), "19700101T000000Z");
        // 2024-02-29 (a leap day) 23:59:59.
        let t = SystemTime::UNIX_EPOCH + Duration::from_secs(1_709_251_199);
        assert_eq!(utc_stamp(t), "20240229T235959Z");
    }

    #[test]
    fn names_are_recognised_strictly() {
        assert!(is_recording("rec-20261217T195500Z.csv", "rec", "csv"));
        assert!(is_recording("rec-20261217T195500Z-3.csv", "rec", "csv"));
        assert!(!is_recording("rec.csv", "rec", "csv"));
        assert!(!is_recording("rec-notes.csv", "rec", "csv"));
        assert!(!is_recording("rec-20261217T195500Z-.csv", "rec", "csv"));
        assert!(!is_recording("other-20261217T195500Z.csv", "rec", "csv"));
    }

    #[test]
    fn same_second_gets_a_counter_and_retention_keeps_the_newest() {
        let dir = std::env::temp_dir().join(format!("motiond-rotate-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let base = dir.join("rec.csv");
        std::fs::write(&base, "legacy").unwrap();
        let t = SystemTime::UNIX_EPOCH + Duration::from_secs(1_797_538_500);
        let mut made = Vec::new();
        for _ in 0..4 {
            let (_, p) = create(&base, 3, 0, t).unwrap();
            made.push(p);
            std::thread::sleep(Duration::from_millis(20));
        }
        assert!(made[1].ends_with("rec-20261217T201500Z-1.csv"), "{made:?}");
        let left: Vec<PathBuf> = recordings(&base)
            .unwrap()
            .into_iter()
            .map(|r| r.0)
            .collect();
        assert_eq!(left.len(), 3);
        assert!(!left.contains(&made[0]));
        assert_eq!(std::fs::read_to_string(&base).unwrap(), "legacy");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
