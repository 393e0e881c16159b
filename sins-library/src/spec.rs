//! The library spec of the command line: `poly:2+trig:1@x_roll,x_pitch,x_yaw`.
//!
//! ```text
//! spec       := sum
//! sum        := product ('+' product)*          concatenation
//! product    := restricted ('*' restricted)*    tensor product; binds tighter than '+'
//! restricted := atom ('@' name (',' name)*)?    the atom on those inputs only
//! atom       := 'poly:' D | 'trig:' K | '(' sum ')'
//! ```
//!
//! `poly:D` is the polynomial of degree D with the constant and cross terms ([`Polynomial`]),
//! `trig:K` the harmonics 1..K of every input ([`Trigonometric`]) with the angle inputs (by
//! name, [`sins_core::angles::is_angle_name`], unless [`parse_with_angles`] says otherwise) in
//! degrees. Blanks between tokens are ignored. A spec whose library could have more than
//! [`crate::MAX_TERMS`] terms is refused before any term is built.

use std::fmt;

use sins_core::angles::is_angle_name;

use crate::{LibraryConfig, MAX_DEGREE, MAX_HARMONICS, Polynomial, Trigonometric};

/// The deepest nesting of parentheses accepted.
pub const MAX_DEPTH: usize = 32;

/// A spec that is not a library, with the place at fault.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SpecError {
    /// The spec as given.
    pub spec: String,
    /// The 1-based column (in characters) of the offending character.
    pub column: usize,
    /// What is wrong there.
    pub message: String,
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} (column {}):\n  {}\n  {}^",
            self.message,
            self.column,
            self.spec,
            " ".repeat(self.column.saturating_sub(1))
        )
    }
}

impl std::error::Error for SpecError {}

/// The library configuration of `spec` for the inputs `input_names`, angle inputs recognised
/// by name.
///
/// ```
/// let names: Vec<String> = ["x_tx", "x_roll"].iter().map(|s| s.to_string()).collect();
/// let config = sins_library::spec::parse("poly:2+trig:1@x_roll", &names).unwrap();
/// let lib = config.build(&sins_core::CustomRegistry::new()).unwrap();
/// assert_eq!(lib.terms(2).unwrap().len(), 6 + 2);
/// let e = sins_library::spec::parse("poly:2+tirg:1", &names).unwrap_err();
/// assert_eq!(e.column, 8);
/// assert!(e.to_string().ends_with("  poly:2+tirg:1\n         ^"));
/// ```
///
/// # Errors
/// A [`SpecError`] pointing at the first character that does not fit the grammar, an input
/// name that is not one of `input_names`, a parameter out of range, or a library too large.
pub fn parse(spec: &str, input_names: &[String]) -> Result<LibraryConfig, SpecError> {
    parse_with_angles(spec, input_names, &|name| is_angle_name(name))
}

/// [`parse`] with the angle inputs (taken in degrees by `trig:K`) chosen by `is_angle`.
///
/// # Errors
/// As [`parse`].
pub fn parse_with_angles(
    spec: &str,
    input_names: &[String],
    is_angle: &dyn Fn(&str) -> bool,
) -> Result<LibraryConfig, SpecError> {
    let mut p = Parser {
        spec,
        chars: spec.char_indices().collect(),
        at: 0,
        depth: 0,
    };
    let node = p.sum()?;
    p.skip_blanks();
    if p.at < p.chars.len() {
        return Err(p.error(p.at, "expected '+', '*', '@' or the end of the spec"));
    }
    let config = p.resolve(&node, input_names, is_angle)?;
    config
        .max_terms(input_names.len())
        .map_err(|e| p.error(0, &e.to_string()))?;
    Ok(config)
}

/// A parsed spec before its input names are resolved; positions index `Parser::chars`.
enum Node {
    Poly(u32),
    Trig(u32),
    Sum(Vec<Node>),
    Tensor(Vec<Node>),
    Restrict(Box<Node>, Vec<(String, usize)>),
}

struct Parser<'a> {
    spec: &'a str,
    chars: Vec<(usize, char)>,
    at: usize,
    depth: usize,
}

impl Parser<'_> {
    fn error(&self, at: usize, message: &str) -> SpecError {
        SpecError {
            spec: self.spec.to_owned(),
            column: at + 1,
            message: message.to_owned(),
        }
    }

    fn peek(&self) -> Option<char> {
        self.chars.get(self.at).map(|&(_, c)| c)
    }

    fn skip_blanks(&mut self) {
        while self.peek().is_some_and(char::is_whitespace) {
            self.at += 1;
        }
    }

    /// Consumes `c` after blanks, if it is next.
    fn eat(&mut self, c: char) -> bool {
        self.skip_blanks();
        let found = self.peek() == Some(c);
        if found {
            self.at += 1;
        }
        found
    }

    fn sum(&mut self) -> Result<Node, SpecError> {
        self.chain('+', Self::product, Node::Sum)
    }

    fn product(&mut self) -> Result<Node, SpecError> {
        self.chain('*', Self::restricted, Node::Tensor)
    }

    /// `operand (op operand)*`, one operand as itself, more wrapped by `wrap`.
    fn chain(
        &mut self,
        op: char,
        operand: fn(&mut Self) -> Result<Node, SpecError>,
        wrap: fn(Vec<Node>) -> Node,
    ) -> Result<Node, SpecError> {
        let mut nodes = vec![operand(self)?];
        while self.eat(op) {
            nodes.push(operand(self)?);
        }
        Ok(if nodes.len() == 1 {
            nodes.remove(0)
        } else {
            wrap(nodes)
        })
    }

    fn restricted(&mut self) -> Result<Node, SpecError> {
        let atom = self.atom()?;
        if !self.eat('@') {
            return Ok(atom);
        }
        let mut names = vec![self.name()?];
        while self.eat(',') {
            names.push(self.name()?);
        }
        Ok(Node::Restrict(Box::new(atom), names))
    }

    /// An input name: a run of characters other than blanks and `+*()@,:`.
    fn name(&mut self) -> Result<(String, usize), SpecError> {
        self.skip_blanks();
        let start = self.at;
        while self
            .peek()
            .is_some_and(|c| !c.is_whitespace() && !"+*()@,:".contains(c))
        {
            self.at += 1;
        }
        if self.at == start {
            return Err(self.error(start, "expected an input name"));
        }
        Ok((self.text(start, self.at).to_owned(), start))
    }

    fn text(&self, from: usize, to: usize) -> &str {
        let byte = |i: usize| self.chars.get(i).map_or(self.spec.len(), |&(b, _)| b);
        &self.spec[byte(from)..byte(to)]
    }

    fn atom(&mut self) -> Result<Node, SpecError> {
        self.skip_blanks();
        let start = self.at;
        if self.eat('(') {
            if self.depth >= MAX_DEPTH {
                return Err(self.error(start, &format!("more than {MAX_DEPTH} nested parentheses")));
            }
            self.depth += 1;
            let inner = self.sum()?;
            self.depth -= 1;
            if !self.eat(')') {
                return Err(self.error(self.at, "expected ')' to close the '(' before"));
            }
            return Ok(inner);
        }
        while self.peek().is_some_and(|c| c.is_ascii_alphabetic()) {
            self.at += 1;
        }
        let word = self.text(start, self.at).to_owned();
        let (what, max) = match word.as_str() {
            "poly" => ("degree", MAX_DEGREE),
            "trig" => ("number of harmonics", MAX_HARMONICS),
            _ => {
                return Err(self.error(
                    start,
                    &if word.is_empty() {
                        "expected a library: poly:D, trig:K or a spec in parentheses".to_owned()
                    } else {
                        format!(
                            "unknown library \"{word}\"; expected poly:D, trig:K or a spec in \
                             parentheses"
                        )
                    },
                ));
            }
        };
        if self.peek() != Some(':') {
            return Err(self.error(
                self.at,
                &format!("expected ':' and the {what} after {word}"),
            ));
        }
        self.at += 1;
        let digits = self.at;
        while self.peek().is_some_and(|c| c.is_ascii_digit()) {
            self.at += 1;
        }
        let value = self.text(digits, self.at).parse::<u32>().ok();
        match value {
            Some(v) if (1..=max).contains(&v) => Ok(if word == "poly" {
                Node::Poly(v)
            } else {
                Node::Trig(v)
            }),
            _ => Err(self.error(
                digits,
                &format!("the {what} of {word} must be an integer from 1 to {max}"),
            )),
        }
    }

    fn resolve(
        &self,
        node: &Node,
        names: &[String],
        is_angle: &dyn Fn(&str) -> bool,
    ) -> Result<LibraryConfig, SpecError> {
        let all = |nodes: &[Node]| {
            nodes
                .iter()
                .map(|n| self.resolve(n, names, is_angle))
                .collect::<Result<Vec<_>, _>>()
        };
        Ok(match node {
            Node::Poly(degree) => LibraryConfig::Polynomial(Polynomial {
                degree: *degree,
                ..Polynomial::default()
            }),
            Node::Trig(harmonics) => LibraryConfig::Trigonometric(Trigonometric {
                harmonics: *harmonics,
                angle_inputs: (0..names.len()).filter(|&i| is_angle(&names[i])).collect(),
            }),
            Node::Sum(parts) => LibraryConfig::Sum { parts: all(parts)? },
            Node::Tensor(factors) => LibraryConfig::Tensor {
                factors: all(factors)?,
            },
            Node::Restrict(inner, chosen) => {
                let mut inputs = Vec::with_capacity(chosen.len());
                for (name, at) in chosen {
                    let i = names.iter().position(|n| n == name).ok_or_else(|| {
                        self.error(
                            *at,
                            &format!(
                                "\"{name}\" is not an input here; the inputs are {}",
                                names.join(", ")
                            ),
                        )
                    })?;
                    if inputs.contains(&i) {
                        return Err(self.error(*at, &format!("input \"{name}\" is chosen twice")));
                    }
                    inputs.push(i);
                }
                let inner_names: Vec<String> = inputs.iter().map(|&i| names[i].clone()).collect();
                LibraryConfig::Restricted {
                    library: Box::new(self.resolve(inner, &inner_names, is_angle)?),
                    inputs,
                }
            }
        })
    }
}
