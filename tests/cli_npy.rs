//! NumPy input: the same data as CSV, as a `.npz` archive of columns, as one `.npy` matrix and
//! as two (`--targets-data`), little- or big-endian, give bit-identical models and
//! predictions; bad NumPy input is refused by name.

mod common;

use std::fs::File;

use common::{Fixture, fails, ok, read_json, s, sins};
use ndarray::{Array2, s};
use ndarray_npy::{NpzWriter, WriteNpyExt};

const INPUTS: &str = "x_tx,x_roll";
const TARGETS: &str = "y_tx,y_roll";

/// 400 rows of x_tx, x_roll, y_tx, y_roll with values of every magnitude the shortest
/// round-trip printing of f64 gives (so CSV text and binary hold the same doubles).
fn values() -> Array2<f64> {
    Array2::from_shape_fn((400, 4), |(i, j)| {
        let t = i as f64;
        let x_tx = 1000.0 + 50.0 * (0.013 * t).cos();
        let x_roll = 20.0 * (0.05 * t).sin();
        match j {
            0 => x_tx,
            1 => x_roll,
            2 => x_tx + 1.0 + 1e-3 * x_roll * x_roll + 0.1 * (0.7 * t).sin(),
            _ => x_roll + 0.5 + 1e-4 * x_tx,
        }
    })
}

fn write_csv(f: &Fixture, v: &Array2<f64>) -> std::path::PathBuf {
    let mut text = String::from("x_tx,x_roll,y_tx,y_roll\n");
    for row in v.rows() {
        let cells: Vec<String> = row.iter().map(|x| format!("{x:?}")).collect();
        text.push_str(&cells.join(","));
        text.push('\n');
    }
    f.write("d.csv", &text)
}

/// `sins fit` on `data` (and `extra`), returning the model file's coefficients.
fn coefficients(f: &Fixture, name: &str, data: &str, extra: &[&str]) -> serde_json::Value {
    let model = f.path(name);
    let mut args = vec![
        "fit",
        "--data",
        data,
        "--inputs",
        INPUTS,
        "--targets",
        TARGETS,
    ];
    args.extend(["--threshold", "1e-6", "--out", s(&model)]);
    args.extend_from_slice(extra);
    ok(&sins(&args));
    read_json(&model)["coefficients"].clone()
}

/// `v` as `numpy.save` writes a `'>f8'` array (C order), which ndarray-npy does not write.
fn big_endian_npy(v: &Array2<f64>) -> Vec<u8> {
    let mut dict = format!(
        "{{'descr': '>f8', 'fortran_order': False, 'shape': ({}, {}), }}",
        v.nrows(),
        v.ncols()
    );
    while !(10 + dict.len() + 1).is_multiple_of(64) {
        dict.push(' ');
    }
    dict.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((dict.len() as u16).to_le_bytes());
    out.extend(dict.as_bytes());
    out.extend(v.iter().flat_map(|x| x.to_be_bytes()));
    out
}

#[test]
fn numpy_and_csv_give_bit_identical_models() {
    let f = Fixture::new();
    let v = values();
    let csv = write_csv(&f, &v);
    let npz = f.path("d.npz");
    let mut archive = NpzWriter::new_compressed(File::create(&npz).unwrap());
    for (j, name) in ["x_tx", "x_roll", "y_tx", "y_roll"].iter().enumerate() {
        archive.add_array(*name, &v.column(j).to_owned()).unwrap();
    }
    archive.finish().unwrap();
    let whole = f.path("d.npy");
    v.write_npy(File::create(&whole).unwrap()).unwrap();
    let (x, y) = (f.path("x.npy"), f.path("y.npy"));
    v.slice(s![.., ..2])
        .to_owned()
        .write_npy(File::create(&x).unwrap())
        .unwrap();
    v.slice(s![.., 2..])
        .to_owned()
        .write_npy(File::create(&y).unwrap())
        .unwrap();

    let big_endian = f.path("be.npy");
    std::fs::write(&big_endian, big_endian_npy(&v)).unwrap();

    let reference = coefficients(&f, "csv.json", s(&csv), &[]);
    assert_eq!(coefficients(&f, "npz.json", s(&npz), &[]), reference);
    assert_eq!(coefficients(&f, "npy.json", s(&whole), &[]), reference);
    let be = coefficients(&f, "be.json", s(&big_endian), &[]);
    assert_eq!(be, reference, "a big-endian .npy");
    let be = coefficients(&f, "be_s.json", s(&big_endian), &["--stream"]);
    assert_eq!(be, reference, "a big-endian .npy, streamed");
    let two = coefficients(&f, "two.json", s(&x), &["--targets-data", s(&y)]);
    assert_eq!(two, reference);

    // Predictions from the three kinds of file agree to the bit.
    let predict = |data: &str, out: &str| {
        let out = f.path(out);
        let model = f.path("csv.json");
        ok(&sins(&[
            "predict",
            "--model",
            s(&model),
            "--data",
            data,
            "--out",
            s(&out),
        ]));
        std::fs::read_to_string(out).unwrap()
    };
    let from_csv = predict(s(&csv), "p_csv.csv");
    assert_eq!(predict(s(&npz), "p_npz.csv"), from_csv);
    assert_eq!(predict(s(&x), "p_npy.csv"), from_csv);
}

#[test]
fn bad_numpy_input_is_refused_by_name() {
    let f = Fixture::new();
    let v = values();
    let whole = f.path("d.npy");
    v.write_npy(File::create(&whole).unwrap()).unwrap();
    let out = f.path("m.json");
    let fit = |data: &str, extra: &[&str], needles: &[&str]| {
        let mut args = vec![
            "fit",
            "--data",
            data,
            "--inputs",
            INPUTS,
            "--targets",
            TARGETS,
        ];
        args.extend(["--out", s(&out)]);
        args.extend_from_slice(extra);
        fails(&args, &out, needles);
    };
    // Three inputs named for a four-column matrix that holds two inputs and two targets.
    let mut args = vec!["fit", "--data", s(&whole), "--inputs", "x_tx,x_roll,y_tx"];
    args.extend(["--targets", TARGETS, "--out", s(&out)]);
    fails(&args, &out, &["d.npy", "4 columns but 5 are named"]);
    let csv = write_csv(&f, &v);
    fit(
        s(&csv),
        &["--targets-data", s(&whole)],
        &["--targets-data", "goes with a .npy"],
    );
    let truncated = f.write("t.npy", "\u{93}NUMPY");
    fit(s(&truncated), &[], &["t.npy", "not a readable .npy file"]);
    let ints = f.path("i.npy");
    Array2::<i64>::zeros((3, 4))
        .write_npy(File::create(&ints).unwrap())
        .unwrap();
    fit(s(&ints), &[], &["i.npy", "only float64 and float32"]);
    let npz = f.path("d.npz");
    let mut archive = NpzWriter::new(File::create(&npz).unwrap());
    archive.add_array("x_tx", &v.column(0).to_owned()).unwrap();
    archive.finish().unwrap();
    fit(s(&npz), &[], &["\"x_roll\" not found", "x_tx"]);
    // A FIFO or a directory named .npy or .npz is refused at once (opening a FIFO would wait
    // for a writer), read whole or in chunks.
    #[cfg(unix)]
    for name in ["p.npy", "p.npz"] {
        let fifo = f.path(name);
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            for extra in [&[][..], &["--stream"][..]] {
                fit(s(&fifo), extra, &[name, "not a regular file"]);
            }
        }
    }
    let dir = f.path("dir.npz");
    std::fs::create_dir(&dir).unwrap();
    fit(s(&dir), &[], &["dir.npz", "not a regular file"]);
    // A NaN is named alike whether the file is read whole or in chunks: the file, and the row
    // as NumPy counts it.
    let mut with_nan = v.clone();
    with_nan[(5, 1)] = f64::NAN;
    let nan = f.path("nan.npy");
    with_nan.write_npy(File::create(&nan).unwrap()).unwrap();
    for extra in [&[][..], &["--stream"][..]] {
        fit(
            s(&nan),
            extra,
            &["nan.npy: row 5 (counting from 0) of column \"x_roll\" is NaN"],
        );
    }
}
