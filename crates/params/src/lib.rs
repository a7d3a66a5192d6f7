//! The parameter registry: what every configuration key means, and what values it allows.
//!
//! Each parameter section (a struct that is one table of the configuration file, such as
//! `[body]`) implements [`Params`] beside its definition: [`Params::PARAMS`] lists each key
//! with its unit, meaning, [`Bounds`] and [`Provenance`], and [`Params::check`] checks the
//! section's own ranges. Checks that relate two sections (a robot must fit in the arena) belong to
//! whoever holds both, the configuration. The registry generates `preyswarm config
//! --explain` and the parameter table of `docs/model.md`.
//!
//! ```
//! use preyswarm_params::{Check, Param, Params, Provenance, RangeError};
//! struct Wheel { radius: f64 }
//! impl Params for Wheel {
//!     const PARAMS: &'static [Param] =
//!         &[Param::new("radius", "m", "radius of the wheel", Provenance::Choice).above(0.0, 1.0)];
//!     fn check(&self, c: &Check) -> Result<(), RangeError> {
//!         Self::PARAMS[0].check(c, self.radius)
//!     }
//! }
//! let e = Wheel { radius: -1.0 }.check(&Check::new("wheel")).unwrap_err();
//! assert_eq!(e.to_string(), "key `wheel.radius` = -1 is out of range: must be above 0 and at most 1 m");
//! ```

#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]

//! Without its default `std` feature the crate keeps only what a control program on a
//! microcontroller needs: [`Param`], [`Bounds`], [`Provenance`] and [`names!`] (whose
//! names then deserialize, display and compare, but do not parse with `str::parse`). The
//! checks and their messages, which allocate, need `std`.

use core::fmt;

/// Where a parameter's default value comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Provenance {
    /// A value the thesis states (or that follows directly from one it states).
    Thesis,
    /// Calibrated against the lone robot's time to find a prey (E0).
    CalibratedE0,
    /// Calibrated against the control colony of E2.
    CalibratedColony,
    /// Not given by the thesis: chosen by preyswarm as plausible for the robots, and free.
    Choice,
}

impl Provenance {
    /// How the provenance is written in tables.
    pub fn name(self) -> &'static str {
        match self {
            Provenance::Thesis => "thesis",
            Provenance::CalibratedE0 => "calibrated to E0",
            Provenance::CalibratedColony => "calibrated to the control colony",
            Provenance::Choice => "our choice",
        }
    }
}

impl fmt::Display for Provenance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One key of a parameter section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Param {
    /// The key within its section, as in the file (`top_speed`).
    pub key: &'static str,
    /// Its unit (`m/s`), or `""` for a pure number, a name or a flag.
    pub unit: &'static str,
    /// What it is, in a phrase.
    pub meaning: &'static str,
    /// Where its default comes from.
    pub provenance: Provenance,
    /// The values a numeric key allows, in its unit; `None` for a name, a flag or a list of
    /// names. Every number of the configuration has bounds, and they are checked before
    /// anything else.
    pub bounds: Option<Bounds>,
}

impl Param {
    /// A key with its unit, meaning and provenance, and no bounds (a name or a flag).
    pub const fn new(key: &'static str, unit: &'static str, meaning: &'static str, provenance: Provenance) -> Param {
        Param { key, unit, meaning, provenance, bounds: None }
    }

    /// This key, allowing the numbers from `min` to `max`, both included.
    pub const fn range(self, min: f64, max: f64) -> Param {
        Param { bounds: Some(Bounds { min, max, min_open: false }), ..self }
    }

    /// This key, allowing the numbers above `min` (excluded) up to `max` (included).
    pub const fn above(self, min: f64, max: f64) -> Param {
        Param { bounds: Some(Bounds { min, max, min_open: true }), ..self }
    }

    #[cfg(feature = "std")]
    /// Checks `v` against the key's bounds (a key without bounds only has to be finite);
    /// `c` names the section.
    pub fn check(&self, c: &Check, v: f64) -> Result<(), RangeError> {
        c.finite(self.key, v)?;
        match self.bounds {
            Some(b) if !b.contains(v) => Err(c.fail(self.key, compact(v), &b.describe(self.unit))),
            _ => Ok(()),
        }
    }
}

#[cfg(feature = "std")]
/// `v` as written in messages: plainly (`0.12`, `2400`), or in scientific notation when
/// that is much shorter (`1e300`, `1e-12`).
pub fn compact(v: f64) -> String {
    let plain = v.to_string();
    let sci = format!("{v:e}");
    if sci.len() + 4 < plain.len() { sci } else { plain }
}

/// The numbers a key allows: from `min` (excluded if `min_open`) to `max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// The smallest value.
    pub min: f64,
    /// The largest value.
    pub max: f64,
    /// Whether `min` itself is refused (a length that must be above 0).
    pub min_open: bool,
}

impl Bounds {
    /// Whether `v` is allowed.
    pub fn contains(&self, v: f64) -> bool {
        v <= self.max && (v > self.min || (!self.min_open && v == self.min))
    }

    #[cfg(feature = "std")]
    /// What is allowed, for messages and tables: `from 0 to 2 m/s`, `above 0, at most 10 m`.
    pub fn describe(&self, unit: &str) -> String {
        let unit = if unit.is_empty() { String::new() } else { format!(" {unit}") };
        if self.min_open {
            format!("must be above {} and at most {}{unit}", self.min, self.max)
        } else {
            format!("must be from {} to {}{unit}", self.min, self.max)
        }
    }

    #[cfg(feature = "std")]
    /// The interval in mathematical notation, for tables: `(0, 2]`, `[0, 1]`.
    pub fn interval(&self) -> String {
        format!("{}{}, {}]", if self.min_open { "(" } else { "[" }, self.min, self.max)
    }
}

#[cfg(feature = "std")]
/// A parameter section of the configuration.
pub trait Params {
    /// Every key of the section, in file order.
    const PARAMS: &'static [Param];
    /// Checks every value of the section against its allowed range; `c` names the section.
    fn check(&self, c: &Check) -> Result<(), RangeError>;

    /// Checks `v`, the value of `key`, against the key's bounds in [`Self::PARAMS`] (a key
    /// the registry does not list only has to be finite).
    fn check_key(c: &Check, key: &str, v: f64) -> Result<(), RangeError>
    where
        Self: Sized,
    {
        match Self::PARAMS.iter().find(|p| p.key == key) {
            Some(p) => p.check(c, v),
            None => c.finite(key, v),
        }
    }
}

#[cfg(feature = "std")]
/// A value outside its allowed range.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RangeError {
    /// The key's full dotted path (`body.top_speed`).
    pub key: String,
    /// The value given, as written in the message.
    pub value: String,
    /// What is allowed.
    pub allowed: String,
}

#[cfg(feature = "std")]
impl fmt::Display for RangeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "key `{}` = {} is out of range: {}", self.key, self.value, self.allowed)
    }
}

#[cfg(feature = "std")]
impl std::error::Error for RangeError {}

#[cfg(feature = "std")]
/// Range checks of one section, naming each key by its full path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Check {
    prefix: String,
}

#[cfg(feature = "std")]
impl Check {
    /// Checks of the section at `prefix` (`"body"`, `"controller.calibration"`; `""` for
    /// keys at the top).
    pub fn new(prefix: &str) -> Check {
        Check { prefix: prefix.to_string() }
    }

    /// Checks of the subsection `name` of this one.
    pub fn sub(&self, name: &str) -> Check {
        Check { prefix: self.key(name) }
    }

    /// The full path of `key` in this section.
    pub fn key(&self, key: &str) -> String {
        if self.prefix.is_empty() { key.to_string() } else { format!("{}.{key}", self.prefix) }
    }

    /// The error for `key` = `value`, which is not `allowed`.
    pub fn fail(&self, key: &str, value: impl fmt::Display, allowed: &str) -> RangeError {
        RangeError { key: self.key(key), value: value.to_string(), allowed: allowed.to_string() }
    }

    /// `v` is a finite number.
    pub fn finite(&self, key: &str, v: f64) -> Result<(), RangeError> {
        if v.is_finite() { Ok(()) } else { Err(self.fail(key, v, "must be a finite number")) }
    }

    /// `v` is finite and above 0.
    pub fn positive(&self, key: &str, v: f64) -> Result<(), RangeError> {
        self.finite(key, v)?;
        if v > 0.0 { Ok(()) } else { Err(self.fail(key, v, "must be greater than 0")) }
    }

    /// `v` is finite and at least 0.
    pub fn non_negative(&self, key: &str, v: f64) -> Result<(), RangeError> {
        self.finite(key, v)?;
        if v >= 0.0 { Ok(()) } else { Err(self.fail(key, v, "must be 0 or more")) }
    }

    /// `v` is finite and in [`lo`, `hi`]; `allowed` says so in the error.
    pub fn within(&self, key: &str, v: f64, lo: f64, hi: f64, allowed: &str) -> Result<(), RangeError> {
        self.finite(key, v)?;
        if v >= lo && v <= hi { Ok(()) } else { Err(self.fail(key, v, allowed)) }
    }

    /// `v` is a probability, in [0, 1].
    pub fn probability(&self, key: &str, v: f64) -> Result<(), RangeError> {
        self.within(key, v, 0.0, 1.0, "a probability must be in [0, 1]")
    }

    /// `v` is a whole number in [`lo`, `hi`].
    pub fn count(&self, key: &str, v: u64, lo: u64, hi: u64) -> Result<(), RangeError> {
        if (lo..=hi).contains(&v) { Ok(()) } else { Err(self.fail(key, v, &format!("from {lo} to {hi}"))) }
    }
}

#[cfg(feature = "std")]
/// A name that is none of a kind's names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownName {
    /// What kind of thing was named (`leaving rule`).
    pub what: &'static str,
    /// The name given.
    pub given: String,
    /// The names there are.
    pub expected: Vec<&'static str>,
}

#[cfg(feature = "std")]
impl fmt::Display for UnknownName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        Unknown { what: self.what, given: &self.given, expected: &self.expected }.fmt(f)
    }
}

#[cfg(feature = "std")]
impl std::error::Error for UnknownName {}

/// Gives an enum of plain variants one name per variant, in one table from which its
/// `name()`, `ALL`, [`fmt::Display`], [`std::str::FromStr`] and serde's `Serialize` and
/// `Deserialize` all come, so the name in a file, a message and a log is always the same.
///
/// ```
/// #[derive(Clone, Copy, Debug, PartialEq, Eq)]
/// enum Colour { Red, Blue }
/// preyswarm_params::names!(Colour, "colour", [Red => "red", Blue => "blue"]);
/// assert_eq!(Colour::Blue.to_string(), "blue");
/// assert_eq!("red".parse::<Colour>(), Ok(Colour::Red));
/// assert_eq!("green".parse::<Colour>().unwrap_err().to_string(), "unknown colour `green`, expected one of `red`, `blue`");
/// assert_eq!(Colour::ALL, [Colour::Red, Colour::Blue]);
/// ```
#[macro_export]
macro_rules! names {
    ($ty:ident, $what:literal, [$($variant:ident => $name:literal),+ $(,)?]) => {
        impl $ty {
            /// Every value, in the order of its names.
            pub const ALL: [$ty; [$($name),+].len()] = [$($ty::$variant),+];

            /// Its name in files, messages and logs.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }

            /// The value of a name written by [`Self::name`].
            pub fn from_name(name: &str) -> Option<$ty> {
                match name {
                    $($name => Some($ty::$variant),)+
                    _ => None,
                }
            }
        }

        impl ::core::fmt::Display for $ty {
            fn fmt(&self, f: &mut ::core::fmt::Formatter<'_>) -> ::core::fmt::Result {
                f.write_str(self.name())
            }
        }

        $crate::__names_from_str!($ty, $what, [$($name),+]);

        impl $crate::serde::Serialize for $ty {
            fn serialize<S: $crate::serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }

        impl<'de> $crate::serde::Deserialize<'de> for $ty {
            fn deserialize<D: $crate::serde::Deserializer<'de>>(d: D) -> Result<$ty, D::Error> {
                struct Name;
                impl $crate::serde::de::Visitor<'_> for Name {
                    type Value = $ty;
                    fn expecting(&self, f: &mut ::core::fmt::Formatter<'_>) -> ::core::fmt::Result {
                        write!(f, "a {} name", $what)
                    }
                    fn visit_str<E: $crate::serde::de::Error>(self, v: &str) -> Result<$ty, E> {
                        $ty::from_name(v).ok_or_else(|| E::custom($crate::Unknown { what: $what, given: v, expected: &[$($name),+] }))
                    }
                }
                d.deserialize_str(Name)
            }
        }
    };
}

/// The `FromStr` of a [`names!`] enum (with `std` only: its error owns the name given).
#[cfg(feature = "std")]
#[doc(hidden)]
#[macro_export]
macro_rules! __names_from_str {
    ($ty:ident, $what:literal, [$($name:literal),+]) => {
        impl ::std::str::FromStr for $ty {
            type Err = $crate::UnknownName;
            fn from_str(s: &str) -> Result<$ty, $crate::UnknownName> {
                $ty::from_name(s).ok_or_else(|| $crate::UnknownName {
                    what: $what,
                    given: s.to_string(),
                    expected: vec![$($name),+],
                })
            }
        }
    };
}

/// Without `std`, [`names!`] enums do not parse with `str::parse` (use `from_name`).
#[cfg(not(feature = "std"))]
#[doc(hidden)]
#[macro_export]
macro_rules! __names_from_str {
    ($($t:tt)*) => {};
}

/// A name that is none of a kind's names, as a borrowed message (no allocation): what a
/// [`names!`] enum's deserializer reports.
#[derive(Clone, Copy, Debug)]
pub struct Unknown<'a> {
    /// What kind of thing was named (`leaving rule`).
    pub what: &'static str,
    /// The name given.
    pub given: &'a str,
    /// The names there are.
    pub expected: &'a [&'static str],
}

impl fmt::Display for Unknown<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "unknown {} `{}`, expected one of ", self.what, self.given)?;
        for (i, n) in self.expected.iter().enumerate() {
            write!(f, "{}`{n}`", if i > 0 { ", " } else { "" })?;
        }
        Ok(())
    }
}

#[doc(hidden)]
pub use serde;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_full_key_and_refuse_what_is_out_of_range() {
        let c = Check::new("controller").sub("calibration");
        assert_eq!(c.key("margin_sd"), "controller.calibration.margin_sd");
        assert!(c.non_negative("margin_sd", 0.0).is_ok());
        let e = c.non_negative("margin_sd", -0.5).unwrap_err();
        assert_eq!(e.key, "controller.calibration.margin_sd");
        assert_eq!(e.allowed, "must be 0 or more");
        assert!(c.positive("x", 0.0).is_err());
        assert_eq!(c.positive("x", f64::NAN).unwrap_err().allowed, "must be a finite number");
        assert!(c.probability("p", 1.0).is_ok() && c.probability("p", 1.0 + 1e-12).is_err());
        assert_eq!(Check::new("").key("top"), "top");
        assert_eq!(c.count("n", 0, 1, 5).unwrap_err().allowed, "from 1 to 5");
        assert!(c.count("n", 5, 1, 5).is_ok());
    }
}
