//! Errors in the CLI's words: parameters named by their flags, advice added.

use sins_core::CoreError;

use super::CliError;

/// Maps a fit's errors into the CLI's, adding to "fewer rows than terms" the command's own way
/// of getting more training rows (`"a larger --train-fraction"`, `"fewer --folds"`): the core's
/// message cannot know which options the command has.
pub fn with_rows_advice(advice: &'static str) -> impl Fn(CoreError) -> CliError {
    move |e| match e {
        CoreError::TooFewRows { .. } => {
            CliError::Invalid(format!("{} (here: {advice})", cli_words(&e.to_string())))
        }
        e => e.into(),
    }
}

/// A vision error whose parameter (by the library's field name) is one of `flags`' fields,
/// named by that field's option instead; other parameters are named as fields, other errors
/// pass through.
pub fn vision_flags(e: pose_vision::VisionError, flags: &[(&str, &'static str)]) -> CliError {
    match e {
        pose_vision::VisionError::InvalidParameter {
            name,
            value,
            expected,
        } => match flags.iter().find(|(field, _)| *field == name) {
            Some((_, option)) => CoreError::invalid(option, value, expected).into(),
            None => CliError::Invalid(format!("{name} = {value}: {expected}")),
        },
        e => e.into(),
    }
}

/// The flag of each parameter the library crates name in their messages (in backticks, by
/// field name: `` `n_points` ``), where it is not simply `--` and the name with dashes.
const FLAG_OF_FIELD: &[(&str, &str)] = &[("ridge_alpha", "--alpha")];

/// The parameters that are flags of this CLI (by field name).
const FIELDS_WITH_FLAGS: &[&str] = &[
    "alpha",
    "degree",
    "folds",
    "gap",
    "grid",
    "inputs",
    "keep",
    "l1_ratio",
    "max_iter",
    "n_points",
    "normalize",
    "ridge_alpha",
    "targets",
    "threshold",
    "train_fraction",
    "train_fractions",
    "unbias",
];

/// A library message in the CLI's words: every backticked parameter (`` `n_points` ``) becomes
/// its flag (`--n-points`); backticked flags lose their backticks; anything else in backticks
/// is left as it is.
pub fn cli_words(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(open) = rest.find('`') {
        out.push_str(&rest[..open]);
        let after = &rest[open + 1..];
        let Some(close) = after.find('`') else {
            out.push_str(&rest[open..]);
            return out;
        };
        let word = &after[..close];
        if word.starts_with("--") {
            out.push_str(word);
        } else if FIELDS_WITH_FLAGS.contains(&word) {
            match FLAG_OF_FIELD.iter().find(|(f, _)| *f == word) {
                Some((_, flag)) => out.push_str(flag),
                None => {
                    out.push_str("--");
                    out.push_str(&word.replace('_', "-"));
                }
            }
        } else {
            out.push('`');
            out.push_str(word);
            out.push('`');
        }
        rest = &after[close + 1..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::cli_words;

    #[test]
    fn library_words_become_flags() {
        assert_eq!(
            cli_words("invalid parameter `n_points` = 0; lower `threshold`"),
            "invalid parameter --n-points = 0; lower --threshold"
        );
        assert_eq!(
            cli_words("`ridge_alpha` and `--folds`"),
            "--alpha and --folds"
        );
        assert_eq!(cli_words("status `AlmostSolved`"), "status `AlmostSolved`");
        assert_eq!(cli_words("an odd ` backtick"), "an odd ` backtick");
    }
}
