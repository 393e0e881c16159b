//! How much memory the normal equations of a library take, checked against what the machine
//! has before the sums are allocated: a wide library's Gram matrix grows with the square of its
//! terms (42 570 terms: 14.5 GB a copy), and the operating system grants such allocations
//! lazily, so that without a check the process aborts, or is killed, part way through.

use crate::error::{CoreError, Result};

/// Copies of the `width²` sums a fit holds at once: the accumulator's closed, open and last
/// partial sums, a chunk's sums on each of two threads, the normal equations and the factor
/// of their solve.
const GRAM_COPIES: u64 = 7;

/// Bytes the normal equations of `n_terms` terms and `n_targets` targets take, all their copies
/// together (the sums are the lower triangle of `[Ψ | Y | 1]ᵀ[Ψ | Y | 1]`, stored square).
pub fn gram_bytes(n_terms: usize, n_targets: usize) -> u64 {
    let width = (n_terms as u64).saturating_add(n_targets as u64 + 1);
    width.saturating_mul(width).saturating_mul(8 * GRAM_COPIES)
}

/// The memory the operating system can still give without swapping (Linux's `MemAvailable`);
/// `None` where that is not known, and then nothing is refused.
pub fn available_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// Sums this small are never checked: every machine that runs the toolkit has the memory, and
/// reading `/proc/meminfo` costs 20–40 µs, 2–3 % of the paper's whole fit.
const UNCHECKED_BYTES: u64 = 256 << 20;

/// [`check_gram_memory`] against the memory the machine has available now, read only when the
/// sums need more than 256 MiB (the paper's 28 terms and 6 targets need 69 kB).
///
/// # Errors
/// As [`check_gram_memory`].
pub fn check_gram_fits(n_terms: usize, n_targets: usize) -> Result<()> {
    if gram_bytes(n_terms, n_targets) <= UNCHECKED_BYTES {
        return Ok(());
    }
    check_gram_memory(n_terms, n_targets, available_bytes())
}

/// Refuses normal equations that need more memory than `available` (bytes; `None`: unknown).
///
/// # Errors
/// [`CoreError::TooWide`], naming the library's size, the memory it needs and the memory there
/// is.
pub fn check_gram_memory(n_terms: usize, n_targets: usize, available: Option<u64>) -> Result<()> {
    let needed = gram_bytes(n_terms, n_targets);
    match available {
        Some(have) if needed > have => Err(CoreError::TooWide {
            n_terms,
            width: n_terms.saturating_add(n_targets + 1),
            copies: GRAM_COPIES,
            needed_gb: needed as f64 / 1e9,
            available_gb: have as f64 / 1e9,
        }),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_fits_anywhere_and_a_huge_library_is_refused_by_size() {
        // 28 terms, 6 targets: 35² values, 7 copies.
        assert_eq!(gram_bytes(28, 6), 35 * 35 * 8 * 7);
        assert!(check_gram_memory(28, 6, Some(1 << 20)).is_ok());
        assert!(check_gram_memory(42_570, 6, None).is_ok());
        let e = check_gram_memory(42_570, 6, Some(16_000_000_000))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("42570 terms need about 101.5 GB") && e.contains("the 16.0 GB"),
            "{e}"
        );
        assert_eq!(gram_bytes(usize::MAX, 6), u64::MAX);
    }

    #[test]
    fn small_sums_pass_unread_and_large_ones_are_measured() {
        assert!(check_gram_fits(28, 6).is_ok());
        // 10⁶ terms need 56 TB: refused wherever the memory is known.
        if available_bytes().is_some() {
            assert!(matches!(
                check_gram_fits(1_000_000, 6),
                Err(CoreError::TooWide { .. })
            ));
        }
    }

    #[test]
    fn this_machine_reports_its_memory() {
        if cfg!(target_os = "linux") {
            assert!(available_bytes().is_some_and(|b| b > 0));
        }
    }
}
