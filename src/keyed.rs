//! Catalogue keys: every catalogued concept (controllers, optimisers,
//! spaces, cascades) is named by a key, the one spelling the config, the
//! command line, Python and results use. [`Keyed`] finds an entry by its
//! key and refuses any other in one line that lists the keys; [`keyed!`]
//! derives `Display`, serde and clap's `ValueEnum` from the key, so no
//! other table spells it.

/// A value named by a key, one of [`Keyed::ALL`].
pub trait Keyed: Copy + PartialEq + Sized + 'static {
    /// What the values are, in refusals ("controller", "optimizer").
    const WHAT: &'static str;
    /// Every value, in catalogue order.
    const ALL: &'static [Self];

    fn key(self) -> &'static str;

    /// One line for `--help`.
    fn help(self) -> &'static str {
        ""
    }

    /// The value spelled `key`, or a one-line refusal listing the keys.
    fn from_key(key: &str) -> Result<Self, String> {
        Self::ALL
            .iter()
            .copied()
            .find(|v| v.key() == key)
            .ok_or_else(|| {
                let keys: Vec<&str> = Self::ALL.iter().map(|v| v.key()).collect();
                format!(
                    "unknown {} '{key}' (expected: {})",
                    Self::WHAT,
                    keys.join(", ")
                )
            })
    }
}

/// `key` and `from_key` as inherent methods, `Display`, serde's
/// `Serialize` and `Deserialize`, and clap's `ValueEnum` of a [`Keyed`]
/// type, all by its key.
macro_rules! keyed {
    ($t:ty) => {
        impl $t {
            /// Its key (without importing [`Keyed`]).
            pub fn key(self) -> &'static str {
                <$t as $crate::keyed::Keyed>::key(self)
            }

            /// The value spelled `key`, or a one-line refusal listing the keys.
            pub fn from_key(key: &str) -> Result<Self, String> {
                <$t as $crate::keyed::Keyed>::from_key(key)
            }
        }

        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str($crate::keyed::Keyed::key(*self))
            }
        }

        impl serde::Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str($crate::keyed::Keyed::key(*self))
            }
        }

        impl<'de> serde::Deserialize<'de> for $t {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let key = String::deserialize(d)?;
                <$t as $crate::keyed::Keyed>::from_key(&key).map_err(serde::de::Error::custom)
            }
        }

        impl clap::ValueEnum for $t {
            fn value_variants<'a>() -> &'a [Self] {
                <$t as $crate::keyed::Keyed>::ALL
            }

            fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
                let help = $crate::keyed::Keyed::help(*self);
                let value = clap::builder::PossibleValue::new($crate::keyed::Keyed::key(*self));
                Some(if help.is_empty() {
                    value
                } else {
                    value.help(help)
                })
            }
        }
    };
}
pub(crate) use keyed;
