//! Which columns are angles, by name.

/// Whether a column name denotes an angle: one of its parts — the name split at anything that
/// is not a letter or digit — is `roll`, `pitch`, `yaw`, `rx`, `ry` or `rz`, in any case.
/// `x_roll`, `Pitch`, `y-rz` are angles; `x_tx`, `yawn`, `rxy` are not.
pub fn is_angle_name(name: &str) -> bool {
    name.split(|c: char| !c.is_ascii_alphanumeric())
        .any(|part| {
            ["roll", "pitch", "yaw", "rx", "ry", "rz"]
                .iter()
                .any(|a| part.eq_ignore_ascii_case(a))
        })
}

#[cfg(test)]
mod tests {
    use super::is_angle_name;

    #[test]
    fn whole_name_parts_only() {
        for yes in ["x_roll", "roll", "Pitch", "y_yaw", "y-rz", "cam.RX", "ry_1"] {
            assert!(is_angle_name(yes), "{yes}");
        }
        for no in ["x_tx", "yawn", "rxy", "troll", "", "x_tz", "pitching"] {
            assert!(!is_angle_name(no), "{no}");
        }
    }
}
