//! The step every library ends with: terms in canonical form, each function once, names unique.

use std::collections::HashMap;

use sins_core::{CoreError, Result, Term};

/// The most terms a library may have (counted before duplicates are removed, so a library is
/// refused before its terms are built): far beyond what least squares can use, small enough
/// that listing them cannot exhaust memory.
pub const MAX_TERMS: usize = 100_000;

/// Refuses `count` terms above [`MAX_TERMS`], naming `what` gave them.
///
/// # Errors
/// [`CoreError::InvalidParameter`] for the field `library`.
pub(crate) fn check_count(count: u128, what: &str) -> Result<usize> {
    match usize::try_from(count) {
        Ok(n) if n <= MAX_TERMS => Ok(n),
        _ => Err(CoreError::invalid(
            "library",
            what,
            format!("it would have {count} terms, more than the limit of {MAX_TERMS}"),
        )),
    }
}

/// `terms` in canonical form ([`Term::canonical`]) with every function kept once, at its first
/// place: `poly:2 + trig:1` has one constant.
///
/// # Errors
/// Two different functions with the same name (a `sin(x)` of an input taken in degrees by one
/// part of the library and in radians by another).
pub(crate) fn finish(terms: Vec<Term>) -> Result<Vec<Term>> {
    let mut seen: HashMap<String, usize> = HashMap::with_capacity(terms.len());
    let mut out: Vec<Term> = Vec::with_capacity(terms.len());
    for term in terms {
        let term = term.canonical();
        let name = term.name(&[]);
        match seen.get(&name) {
            Some(&k) if out[k] == term => {}
            Some(_) => {
                return Err(CoreError::invalid(
                    "library",
                    name,
                    "two different terms have this name: one part of the library takes the \
                     input in degrees and another in radians; declare its angle inputs alike",
                ));
            }
            None => {
                seen.insert(name, out.len());
                out.push(term);
            }
        }
    }
    Ok(out)
}
