//! The camera file's JSON shape, read field by field so that every message names the field
//! at fault and what it takes.

use serde::{Deserialize, Serialize};

use super::Camera;
use crate::error::{Result, VisionError};

/// The file shape; converting it into a [`Camera`] validates it. It is read field by field
/// ([`CameraVisitor`]) so that every message names the field at fault and what it takes.
#[derive(Serialize)]
pub(super) struct CameraJson {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    width: u32,
    height: u32,
    distortion: [f64; 5],
}

/// The camera JSON's fields, in file order.
const FIELDS: [&str; 7] = ["fx", "fy", "cx", "cy", "width", "height", "distortion"];

impl<'de> Deserialize<'de> for CameraJson {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_map(CameraVisitor)
    }
}

/// Reads the camera object's fields in any order, refusing unknown and repeated ones.
///
/// serde's derived reader reports the distortion array's 6th value as "trailing characters" and
/// a number out of `f64`'s range without its field; this one says which field is wrong and what
/// it takes.
struct CameraVisitor;

impl<'de> serde::de::Visitor<'de> for CameraVisitor {
    type Value = CameraJson;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(
            "a camera object {\"fx\", \"fy\", \"cx\", \"cy\", \"width\", \"height\", \
             \"distortion\": [k1, k2, p1, p2, k3]}",
        )
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<CameraJson, A::Error> {
        use serde::de::Error;
        let mut pixels: [Option<f64>; 4] = [None; 4];
        let mut size: [Option<u32>; 2] = [None; 2];
        let mut distortion: Option<[f64; 5]> = None;
        while let Some(key) = map.next_key::<String>()? {
            let field = FIELDS.iter().position(|f| *f == key).ok_or_else(|| {
                A::Error::custom(format!(
                    "unknown camera field `{key}`; a camera has the fields {}",
                    FIELDS.join(", ")
                ))
            })?;
            let bad = |what: &str, e: A::Error| {
                A::Error::custom(format!(
                    "camera field `{key}` takes {what}: {}",
                    without_position(&e.to_string())
                ))
            };
            let repeated = match field {
                0..=3 => pixels[field]
                    .replace(
                        map.next_value()
                            .map_err(|e| bad("a finite number of pixels", e))?,
                    )
                    .is_some(),
                4 | 5 => size[field - 4]
                    .replace(
                        map.next_value()
                            .map_err(|e| bad("a whole number of pixels, at least 1", e))?,
                    )
                    .is_some(),
                _ => {
                    let values: Vec<f64> = map.next_value().map_err(|e| {
                        bad(
                            "a list of 5 numbers [k1, k2, p1, p2, k3] (OpenCV's order)",
                            e,
                        )
                    })?;
                    let values: [f64; 5] = values.try_into().map_err(|v: Vec<f64>| {
                        A::Error::custom(format!(
                            "camera field `distortion` takes 5 values [k1, k2, p1, p2, k3] \
                             (OpenCV's order), got {}{}",
                            v.len(),
                            if v.len() > 5 {
                                "; this camera model has no higher terms (OpenCV's rational \
                                 k4–k6, thin-prism s1–s4 or tilt τx, τy): recalibrate with the \
                                 5-coefficient model"
                            } else {
                                ""
                            }
                        ))
                    })?;
                    distortion.replace(values).is_some()
                }
            };
            if repeated {
                return Err(A::Error::custom(format!(
                    "camera field `{key}` is given twice"
                )));
            }
        }
        let missing = |name: &str| {
            A::Error::custom(format!(
                "missing field `{name}`: a camera needs {}",
                FIELDS.join(", ")
            ))
        };
        let [fx, fy, cx, cy] = [0, 1, 2, 3].map(|i| pixels[i].ok_or_else(|| missing(FIELDS[i])));
        let [width, height] = [0, 1].map(|i| size[i].ok_or_else(|| missing(FIELDS[4 + i])));
        Ok(CameraJson {
            fx: fx?,
            fy: fy?,
            cx: cx?,
            cy: cy?,
            width: width?,
            height: height?,
            distortion: distortion.ok_or_else(|| missing("distortion"))?,
        })
    }
}

/// A parser message without its trailing " at line L column C": the message it goes into gets
/// the position of its own.
fn without_position(message: &str) -> &str {
    match message.rfind(" at line ") {
        Some(at)
            if message[at + 9..]
                .split(" column ")
                .all(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit())) =>
        {
            &message[..at]
        }
        _ => message,
    }
}

impl TryFrom<CameraJson> for Camera {
    type Error = VisionError;
    fn try_from(j: CameraJson) -> Result<Self> {
        Camera::new(j.fx, j.fy, j.cx, j.cy, j.width, j.height, j.distortion)?.plausible()
    }
}

impl From<Camera> for CameraJson {
    fn from(c: Camera) -> Self {
        Self {
            fx: c.fx,
            fy: c.fy,
            cx: c.cx,
            cy: c.cy,
            width: c.width,
            height: c.height,
            distortion: c.distortion,
        }
    }
}
