use super::*;
use ndarray::array;

fn names() -> Vec<String> {
    vec!["x_tx".into(), "x_ty".into()]
}

#[test]
fn names_follow_the_convention() {
    let n = names();
    assert_eq!(Term::Constant.name(&n), "1");
    assert_eq!(Term::linear(0).name(&n), "x_tx");
    let m = Term::Monomial {
        factors: vec![(0, 1), (1, 1)],
    };
    assert_eq!(m.name(&n), "x_tx*x_ty");
    let sq = Term::Monomial {
        factors: vec![(0, 2)],
    };
    assert_eq!(sq.name(&n), "x_tx^2");
    assert_eq!(
        Term::Monomial {
            factors: vec![(1, 3)]
        }
        .name(&n),
        "x_ty^3"
    );
    assert_eq!(
        Term::Sin {
            input: 1,
            frequency: 2.0,
            degrees: false
        }
        .name(&n),
        "sin(2*x_ty)"
    );
    let p = Term::Product {
        factors: vec![
            Term::Constant,
            sq.clone(),
            Term::Cos {
                input: 1,
                frequency: 1.0,
                degrees: false,
            },
        ],
    };
    assert_eq!(p.name(&n), "x_tx^2*cos(x_ty)");
}

#[test]
fn evaluates_columns() {
    let x = array![[2.0, 3.0], [-1.0, 0.5]];
    let mut out = [0.0; 2];
    Term::Monomial {
        factors: vec![(0, 2), (1, 1)],
    }
    .eval_into(x.view(), &mut out);
    assert_eq!(out, [12.0, 0.5]);
    Term::Monomial {
        factors: vec![(0, 5)],
    }
    .eval_into(x.view(), &mut out);
    assert_eq!(out, [32.0, -1.0]);
    Term::Product {
        factors: vec![
            Term::linear(0),
            Term::Sin {
                input: 1,
                frequency: 0.0,
                degrees: false,
            },
        ],
    }
    .eval_into(x.view(), &mut out);
    assert_eq!(out, [0.0, 0.0]);
}

#[test]
fn monomials_equal_their_factors_multiplied_into_ones() {
    // The value of a monomial is 1·x_a^p·x_b^q… in factor order, bit for bit, on
    // column-major (contiguous) and row-major (strided) inputs alike.
    let rows = 37;
    let x = ndarray::Array2::from_shape_fn((rows, 3), |(r, c)| {
        ((r * 7 + c * 3) as f64 * 0.37).sin() * 1000.0 + c as f64
    });
    let columns = x.t().as_standard_layout().reversed_axes().to_owned();
    assert!(columns.column(0).as_slice().is_some());
    for factors in [
        vec![(0, 1), (1, 1)],
        vec![(1, 2)],
        vec![(2, 1)],
        vec![(0, 2), (1, 3), (2, 1)],
        vec![(0, 1), (2, 4)],
    ] {
        let term = Term::Monomial {
            factors: factors.clone(),
        };
        for data in [&x, &columns] {
            let mut out = vec![0.0; rows];
            term.eval_into(data.view(), &mut out);
            for (r, value) in out.iter().enumerate() {
                let expected = factors
                    .iter()
                    .fold(1.0, |acc, &(i, p)| acc * powi(data[(r, i)], p));
                assert_eq!(value.to_bits(), expected.to_bits(), "{factors:?} row {r}");
            }
        }
    }
}

#[test]
fn only_canonical_terms_pass_the_check() {
    let mono = |factors: Vec<(usize, u32)>| Term::Monomial { factors };
    assert!(mono(vec![(0, 1), (2, 3)]).check().is_ok());
    for bad in [
        mono(vec![]),
        mono(vec![(1, 1), (1, 1)]),
        mono(vec![(2, 1), (0, 1)]),
        mono(vec![(0, 0)]),
        mono(vec![(0, MAX_POWER + 1)]),
        Term::Sin {
            input: 0,
            frequency: f64::NAN,
            degrees: false,
        },
        Term::Product { factors: vec![] },
        Term::Product {
            factors: vec![Term::linear(0), mono(vec![])],
        },
    ] {
        assert!(bad.check().is_err(), "{bad:?}");
    }
    let e = mono(vec![(1, 1), (1, 1)]).check().unwrap_err();
    assert!(e.contains("x^2"), "{e}");
}

#[test]
fn one_canonical_form_per_function() {
    let mono = |factors: Vec<(usize, u32)>| Term::Monomial { factors };
    let sin = |input, frequency| Term::Sin {
        input,
        frequency,
        degrees: false,
    };
    // x*x is x^2, inputs sorted, zero powers dropped, nothing left is the constant.
    assert_eq!(
        mono(vec![(1, 1), (0, 1), (1, 1)]).canonical(),
        mono(vec![(0, 1), (1, 2)])
    );
    assert_eq!(mono(vec![(0, 0)]).canonical(), Term::Constant);
    // Nested products flatten, constants drop out, monomials multiply, factors sort.
    let p = Term::product(vec![
        sin(1, 2.0),
        Term::Constant,
        Term::Product {
            factors: vec![Term::linear(0), sin(0, 1.0), Term::linear(0)],
        },
        mono(vec![(1, 1)]),
    ]);
    assert_eq!(
        p,
        Term::Product {
            factors: vec![mono(vec![(0, 2), (1, 1)]), sin(0, 1.0), sin(1, 2.0)]
        }
    );
    assert_eq!(p.name(&names()), "x_tx^2*x_ty*sin(x_tx)*sin(2*x_ty)");
    assert!(p.check().is_ok());
    assert_eq!(
        Term::product(vec![Term::Constant, sin(0, 1.0)]),
        sin(0, 1.0)
    );
    assert_eq!(Term::product(vec![Term::Constant]), Term::Constant);
    assert_eq!(
        Term::product(vec![Term::linear(1), Term::linear(0)]),
        mono(vec![(0, 1), (1, 1)])
    );
    // The order of the factors does not matter.
    assert_eq!(
        Term::product(vec![sin(1, 2.0), Term::linear(0)]),
        Term::product(vec![Term::linear(0), sin(1, 2.0)])
    );
    // Non-canonical products are refused with their canonical name.
    let e = Term::Product {
        factors: vec![sin(0, 1.0), Term::linear(0)],
    }
    .check()
    .unwrap_err();
    assert!(e.contains("x0*sin(x0)"), "{e}");
    assert!(
        Term::Product {
            factors: vec![Term::Constant, sin(0, 1.0)]
        }
        .check()
        .is_err()
    );
}

#[test]
fn degrees_convert_inside_the_term_only() {
    let x = array![[90.0], [30.0]];
    let mut out = [0.0; 2];
    let s = Term::Sin {
        input: 0,
        frequency: 1.0,
        degrees: true,
    };
    s.eval_into(x.view(), &mut out);
    assert!((out[0] - 1.0).abs() < 1e-15 && (out[1] - 0.5).abs() < 1e-15);
    assert_eq!(s.name(&["x_roll".into()]), "sin(x_roll)");
    let c = Term::Cos {
        input: 0,
        frequency: 2.0,
        degrees: true,
    };
    c.eval_into(x.view(), &mut out);
    assert!((out[0] + 1.0).abs() < 1e-15 && (out[1] - 0.5).abs() < 1e-15);
    assert_eq!(c.name(&["x_roll".into()]), "cos(2*x_roll)");
    // Radian terms are stored as before: no `degrees` field.
    let r = serde_json::to_string(&Term::Sin {
        input: 0,
        frequency: 1.0,
        degrees: false,
    })
    .unwrap();
    assert_eq!(r, r#"{"kind":"sin","input":0,"frequency":1.0}"#);
}

#[test]
fn json_round_trip() {
    let t = Term::Product {
        factors: vec![
            Term::Monomial {
                factors: vec![(0, 2)],
            },
            Term::Sin {
                input: 1,
                frequency: 0.5,
                degrees: false,
            },
        ],
    };
    let s = serde_json::to_string(&t).unwrap();
    assert_eq!(serde_json::from_str::<Term>(&s).unwrap(), t);
}
