//! `sins marker` on real files: the PNG is pixel-identical to OpenCV's `generateImageMarker`
//! (hashes of OpenCV 5.1.0's images, padded with `numpy.pad(…, constant_values=255)` for the
//! quiet zone), and bad arguments are refused with the option named and nothing written.

mod common;
use common::{Fixture, fails, ok, read_gray_png, s, sins, stdout};

/// FNV-1a 64, as the reference hashes were computed.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[test]
fn markers_are_pixel_identical_to_opencv() {
    let f = Fixture::new();
    // (id, P, quiet zone, border, side of the file, OpenCV's hash)
    let cases = [
        (0, 7, 0, 1, 7, 0xD1D9_C621_CDA2_8B3D_u64),
        (3, 100, 1, 1, 134, 0x037A_FCFB_D5B2_A098),
        (99, 203, 2, 1, 339, 0x347D_D406_1BB4_C99F),
        (12, 50, 1, 2, 62, 0x090A_0CFD_7373_3F4A),
    ];
    for (id, p, quiet, border, side, hash) in cases {
        let out = f.path(&format!("m{id}.png"));
        let o = sins(&[
            "marker",
            "--id",
            &id.to_string(),
            "--pixels",
            &p.to_string(),
            "--quiet-zone",
            &quiet.to_string(),
            "--border-bits",
            &border.to_string(),
            "--out",
            s(&out),
        ]);
        ok(&o);
        assert!(
            stdout(&o).contains(&format!("marker {id}")),
            "{}",
            stdout(&o)
        );
        let (w, h, pixels) = read_gray_png(&out);
        assert_eq!((w, h), (side, side));
        assert_eq!(fnv1a(&pixels), hash, "id {id}, {p} px, quiet zone {quiet}");
    }
}

#[test]
fn bad_arguments_are_refused_and_nothing_is_written() {
    let f = Fixture::new();
    let out = f.path("m.png");
    let o = s(&out);
    let cases: [(&[&str], &[&str]); 7] = [
        (&["--id", "100", "--pixels", "60"], &["--id", "0 to 99"]),
        (&["--id", "-1", "--pixels", "60"], &["--id"]),
        (&["--id", "1", "--pixels", "5"], &["--pixels", "6 to 10000"]),
        (
            &["--id", "1", "--pixels", "7", "--border-bits", "2"],
            &["--pixels", "8 to 10000"],
        ),
        (
            &["--id", "1", "--pixels", "60", "--border-bits", "0"],
            &["--border-bits"],
        ),
        (
            &["--id", "1", "--pixels", "60", "--quiet-zone", "17"],
            &["--quiet-zone"],
        ),
        (
            &["--id", "1", "--pixels", "9000", "--quiet-zone", "2"],
            &["--quiet-zone", "10000 px limit"],
        ),
    ];
    for (args, needles) in cases {
        let mut all = vec!["marker"];
        all.extend_from_slice(args);
        all.extend_from_slice(&["--out", o]);
        fails(&all, &out, needles);
    }
    let missing = f.path("no-such-dir/m.png");
    fails(
        &[
            "marker",
            "--id",
            "1",
            "--pixels",
            "60",
            "--out",
            s(&missing),
        ],
        &missing,
        &["no-such-dir"],
    );
}
