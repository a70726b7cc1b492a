//! Serde support (the `serde` feature): the parameters of each law and
//! block read and written under the flat `[controller]` keys of a scenario
//! file (`k1`, `surface`, `tau_f`, `smc_phi`, ...).
//!
//! Plain gain structs derive `Serialize`/`Deserialize` with their fields
//! renamed to the keys. A block whose parameters are an enum with data
//! ([`crate::Surface`], [`crate::CrossTerm`], [`crate::Compensation`]) or
//! computed values ([`crate::RbfParams`]'s centres) goes through a flat
//! struct of its keys, declared next to the block ([`via_keys!`]): the
//! option's name (`surface = "first-order"`) and the values of every
//! alternative (`tau_f`), so that writing the default parameters gives
//! every key with its default, and reading needs the values of the chosen
//! alternative only (a missing one is serde's `missing_field` error naming
//! the key).

use serde::de::{Error, SeqAccess, Visitor};
use serde::ser::SerializeSeq;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// `Some(value)`, or serde's missing-field error for `key`.
pub(crate) fn need<T, E: Error>(value: Option<T>, key: &'static str) -> Result<T, E> {
    value.ok_or_else(|| E::missing_field(key))
}

/// `Serialize` and `Deserialize` of a block through its flat keys struct
/// `$keys`, which provides `from_block(&block) -> Self` and
/// `into_block<E: serde::de::Error>(self) -> Result<block, E>`.
macro_rules! via_keys {
    ($block:ident, $keys:ident $(, const $n:ident)?) => {
        impl<T: $crate::real::Real + serde::Serialize $(, const $n: usize)?> serde::Serialize
            for $block<T $(, $n)?>
        {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                serde::Serialize::serialize(&$keys::from_block(self), s)
            }
        }

        impl<'de, T: $crate::real::Real + serde::Deserialize<'de> $(, const $n: usize)?> serde::Deserialize<'de>
            for $block<T $(, $n)?>
        {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                <$keys<T $(, $n)?> as serde::Deserialize<'de>>::deserialize(d)?.into_block()
            }
        }
    };
}
pub(crate) use via_keys;

/// Up to `N` rows of a list (the rest counted, not kept): a fixed-capacity
/// list for `no_std` without allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rows<R, const N: usize> {
    /// The first `min(len, N)` rows; the others are `R::default()`.
    pub rows: [R; N],
    /// How many rows the list had.
    pub len: usize,
}

impl<R: Serialize, const N: usize> Serialize for Rows<R, N> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let n = self.len.min(N);
        let mut seq = s.serialize_seq(Some(n))?;
        for r in &self.rows[..n] {
            seq.serialize_element(r)?;
        }
        seq.end()
    }
}

struct RowsVisitor<R, const N: usize>(core::marker::PhantomData<R>);

impl<'de, R: Deserialize<'de> + Copy + Default, const N: usize> Visitor<'de> for RowsVisitor<R, N> {
    type Value = Rows<R, N>;
    fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("a list")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut out = Rows { rows: [R::default(); N], len: 0 };
        while let Some(r) = seq.next_element::<R>()? {
            if out.len < N {
                out.rows[out.len] = r;
            }
            out.len += 1;
        }
        Ok(out)
    }
}

impl<'de, R: Deserialize<'de> + Copy + Default, const N: usize> Deserialize<'de> for Rows<R, N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_seq(RowsVisitor(core::marker::PhantomData))
    }
}

/// `serde(with = "crate::keys::wheels")`: a per-wheel array read from and
/// written as a list of one value per wheel (trailing zeros are wheels the
/// robot does not have).
pub(crate) mod wheels {
    use super::Rows;
    use crate::real::Real;
    use crate::wheels::{Wheels, MAX_WHEELS};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub(crate) fn serialize<T: Real + Serialize, S: Serializer>(w: &Wheels<T>, s: S) -> Result<S::Ok, S::Error> {
        let len = w.iter().rposition(|x| *x != T::zero()).map_or(0, |i| i + 1);
        Rows { rows: *w, len }.serialize(s)
    }

    pub(crate) fn deserialize<'de, T: Real + Deserialize<'de>, D: Deserializer<'de>>(
        d: D,
    ) -> Result<Wheels<T>, D::Error> {
        let rows = Rows::<T, MAX_WHEELS>::deserialize(d)?;
        if rows.len > MAX_WHEELS {
            return Err(serde::de::Error::invalid_length(rows.len, &"at most 8 values (one per wheel)"));
        }
        Ok(rows.rows)
    }
}
