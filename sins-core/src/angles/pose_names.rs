//! Which of the six pose values a column holds, by its name.

use super::has_part;

/// The six pose values by name, in the order [`pose_component`] numbers them.
pub const POSE_VALUES: [&str; 6] = ["tx", "ty", "tz", "roll", "pitch", "yaw"];

/// The name parts of each of the six pose values, in the order `[tx, ty, tz, roll, pitch, yaw]`.
const POSE_PARTS: [&[&str]; 6] = [
    &["tx"],
    &["ty"],
    &["tz"],
    &["roll", "rx"],
    &["pitch", "ry"],
    &["yaw", "rz"],
];

/// Which of the six pose values `[tx, ty, tz, roll, pitch, yaw]` a column of this name holds,
/// by its name parts as [`is_angle_name`](super::is_angle_name) splits them: `x_tx` → 0, `y_yaw` and `cam.rz` → 5;
/// `None` when no part, or parts of two values (`tx_roll`), mark one.
///
/// ```
/// use sins_core::angles::pose_component;
/// assert_eq!(pose_component("x_tz"), Some(2));
/// assert_eq!(pose_component("Y_Pitch"), Some(4));
/// assert_eq!(pose_component("speed"), None);
/// ```
pub fn pose_component(name: &str) -> Option<usize> {
    let mut found = (0..6).filter(|&c| has_part(name, POSE_PARTS[c]));
    match (found.next(), found.next()) {
        (Some(c), None) => Some(c),
        _ => None,
    }
}
