//! Targets that read files: CSV tables, model files, camera files and PnP cases.

use std::path::Path;

use nalgebra::{Vector2, Vector3};
use ndarray::Array2;
use pose_vision::pnp::batch::PnpBatch;
use pose_vision::{Camera, PnpParams, Pose};
use sins_core::{Dataset, SparseModel, Table};
use sins_library::Polynomial;
use sins_solvers::Stlsq;

use super::all_finite;
use crate::{Target, Verdict};

/// `Table::from_reader`, then parsing every column, then (for two or more) a degree-1 fit.
pub struct CsvTable;

impl Target for CsvTable {
    fn name(&self) -> &'static str {
        "csv"
    }

    fn seeds(&self) -> Vec<Vec<u8>> {
        let mut poses = String::from("t,x_tx,x_roll,y_tx,note\n");
        for i in 0..40 {
            let f = f64::from(i);
            poses.push_str(&format!(
                "{i},{},{},{},\"a, b\"\n",
                1000.0 + 3.0 * f,
                170.0 - f / 7.0,
                1001.5 + 2.9 * f
            ));
        }
        vec![
            poses.into_bytes(),
            b"a,b\n1,2\n3,4\n5,6.5\n".to_vec(),
            "\u{feff}x;y\r\n1;2\r\n".as_bytes().to_vec(),
            b"x,y\n\"1\",\"2\"\n,\n".to_vec(),
        ]
    }

    fn run(&self, input: &[u8]) -> Result<Verdict, String> {
        let Ok(table) = Table::from_reader(input, Path::new("fuzz.csv")) else {
            return Ok(Verdict::Rejected);
        };
        let headers = table.headers().to_vec();
        let Ok(values) = table.columns(&headers) else {
            return Ok(Verdict::Rejected);
        };
        all_finite("a parsed column", values.iter())?;
        if headers.len() >= 2 {
            let (x, y) = (&headers[..1], &headers[headers.len() - 1..]);
            if let Ok(data) = Dataset::from_table(&table, x, y) {
                let fit = SparseModel::fit(&data, &polynomial(1), &stlsq());
                if let Ok(model) = &fit {
                    all_finite("fitted coefficients", model.coefficients().iter())?;
                }
            }
        }
        Ok(Verdict::Accepted)
    }
}

/// `SparseModel::from_json`, then predicting, printing and a JSON round trip.
pub struct ModelJson;

impl Target for ModelJson {
    fn name(&self) -> &'static str {
        "model"
    }

    fn seeds(&self) -> Vec<Vec<u8>> {
        // A real fit: 3 inputs, a quadratic library, 2 targets.
        let m = 60;
        let x = Array2::from_shape_fn((m, 3), |(i, j)| {
            let t = i as f64;
            [1000.0 + 5.0 * t, -30.0 + (t / 3.0).sin(), 170.0 - t / 9.0][j]
        });
        let y = Array2::from_shape_fn((m, 2), |(i, t)| x[(i, t)] * 1.01 + (i % 5) as f64);
        let names = |p: &str, n: usize| (0..n).map(|i| format!("{p}{i}")).collect();
        let data = Dataset::new(x, y, names("x", 3), names("y", 2)).expect("valid data");
        let model = SparseModel::fit(&data, &polynomial(2), &stlsq()).expect("fit");
        vec![model.to_json().expect("json").into_bytes()]
    }

    fn run(&self, input: &[u8]) -> Result<Verdict, String> {
        let Ok(text) = std::str::from_utf8(input) else {
            return Ok(Verdict::Rejected);
        };
        let Ok(model) = SparseModel::from_json(text, Path::new("fuzz.json")) else {
            return Ok(Verdict::Rejected);
        };
        let _ = model.equations();
        let n = model.inputs().len();
        let x = Array2::from_shape_fn((4, n), |(i, j)| (i as f64 - 1.5) * (j as f64 + 0.5));
        if let Ok(p) = model.predict(x.view()) {
            all_finite("a prediction", p.iter())?;
        }
        let again = model
            .to_json()
            .and_then(|t| SparseModel::from_json(&t, Path::new("again.json")));
        match again {
            Ok(back) if back == model => Ok(Verdict::Accepted),
            Ok(_) => Err("a save/load round trip changed the model".into()),
            Err(e) => Err(format!("a loaded model cannot be saved and reloaded: {e}")),
        }
    }
}

/// `Camera::from_json_str`, then projecting and undistorting.
pub struct CameraJson;

impl Target for CameraJson {
    fn name(&self) -> &'static str {
        "camera"
    }

    fn seeds(&self) -> Vec<Vec<u8>> {
        let distorted = r#"{"fx": 612.5, "fy": 611.9, "cx": 320.2, "cy": 238.7, "width": 640,
            "height": 480, "distortion": [-0.12, 0.03, 0.001, -0.0005, 0.002]}"#;
        vec![
            Camera::telephoto_640x480()
                .to_json_string()
                .expect("camera json")
                .into_bytes(),
            distorted.as_bytes().to_vec(),
        ]
    }

    fn run(&self, input: &[u8]) -> Result<Verdict, String> {
        let Ok(text) = std::str::from_utf8(input) else {
            return Ok(Verdict::Rejected);
        };
        let Ok(camera) = Camera::from_json_str(text) else {
            return Ok(Verdict::Rejected);
        };
        let pose = Pose::identity();
        for p in [[0.0, 0.0, 1000.0], [150.0, -90.0, 800.0], [-1e3, 1e3, 10.0]] {
            if let Ok(uv) = camera.project(&pose, &Vector3::from(p)) {
                all_finite("a projection", uv.iter())?;
            }
        }
        for uv in [[0.0, 0.0], [319.5, 239.5], [639.0, 479.0]] {
            if let Ok(xy) = camera.undistort_pixel(&Vector2::from(uv)) {
                all_finite("an undistorted point", xy.iter())?;
            }
        }
        Ok(Verdict::Accepted)
    }
}

/// The `sins pnp` input file: parse, then solve every case.
pub struct PnpCases;

impl Target for PnpCases {
    fn name(&self) -> &'static str {
        "pnp-cases"
    }

    fn seeds(&self) -> Vec<Vec<u8>> {
        let camera = Camera::telephoto_640x480();
        let object: Vec<[f64; 3]> = (0..10)
            .map(|i| {
                let f = f64::from(i);
                [
                    (f * 37.0) % 200.0 - 100.0,
                    (f * 53.0) % 160.0 - 80.0,
                    (f * 29.0) % 120.0 - 60.0,
                ]
            })
            .collect();
        let pose = Pose::from_rpy_deg(170.0, 10.0, 5.0, &Vector3::new(20.0, -10.0, 1500.0));
        let image: Vec<[f64; 2]> = object
            .iter()
            .map(|&p| camera.project(&pose, &p.into()).expect("in front").into())
            .collect();
        let file = serde_json::json!({
            "camera": camera,
            "object_points": object,
            "cases": [{"image_points": image}, {"image_points": &image[..5]}],
        });
        vec![file.to_string().into_bytes()]
    }

    fn run(&self, input: &[u8]) -> Result<Verdict, String> {
        let Ok(text) = std::str::from_utf8(input) else {
            return Ok(Verdict::Rejected);
        };
        let Ok(batch) = PnpBatch::from_json(text) else {
            return Ok(Verdict::Rejected);
        };
        let solver = PnpParams::default().check().map_err(|e| e.to_string())?;
        for result in batch.solve(&solver).iter().flatten() {
            check_pnp(result)?;
        }
        Ok(Verdict::Accepted)
    }
}

/// A PnP result's numbers are finite.
pub(super) fn check_pnp(r: &pose_vision::PnpResult) -> Result<(), String> {
    all_finite("a PnP translation", r.pose.translation.iter())?;
    all_finite("a PnP rotation", r.pose.rodrigues().iter())?;
    all_finite("a PnP reprojection RMSE", [r.rmse_px].iter())?;
    if let Some(c) = &r.covariance {
        all_finite("a PnP covariance", c.iter())?;
    }
    Ok(())
}

pub(super) fn polynomial(degree: u32) -> Polynomial {
    Polynomial::new(degree).expect("degree in range")
}

fn stlsq() -> Stlsq {
    Stlsq::new(0.001).expect("valid threshold")
}
