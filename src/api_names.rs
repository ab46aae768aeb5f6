//! The API names of the field-less enums, written once per enum by [`api_names!`]: every
//! variant (`ALL`), its name (`name`) and the variant of a name (`from_name`). Where a type
//! is serialised too, its serde names are these names (the test below holds every user to it).

/// Gives a field-less enum `ALL` (every variant, in declaration order), `name()` and
/// `from_name()` from one list of its variants and their API names:
///
/// ```text
/// api_names!(ModeKind(&self) { Straight => "straight", Left => "left", Right => "right" });
/// ```
///
/// `(&self)` or `(self)` is the receiver of `name`. A variant left out of the list fails to
/// compile (the match in `name` is exhaustive), and so does a list out of declaration order.
macro_rules! api_names {
    ($ty:ident(&self) { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// The API name (its serde name where the type is serialised).
            pub fn name(&self) -> &'static str {
                match self {
                    $($ty::$variant => $name,)+
                }
            }
        }
        $crate::api_names::api_names!(@rest $ty { $($variant => $name),+ });
    };
    ($ty:ident(self) { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// The API name (its serde name where the type is serialised).
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name,)+
                }
            }
        }
        $crate::api_names::api_names!(@rest $ty { $($variant => $name),+ });
    };
    (@rest $ty:ident { $($variant:ident => $name:literal),+ }) => {
        impl $ty {
            /// Every variant, in declaration order.
            pub const ALL: [$ty; [$($name),+].len()] = [$($ty::$variant),+];

            /// The variant whose API name is `name`, exactly (case and all).
            pub fn from_name(name: &str) -> Option<$ty> {
                match name {
                    $($name => Some($ty::$variant),)+
                    _ => None,
                }
            }
        }
        // `ALL` lists the variants as the type declares them (serde and the schemas use that order).
        const _: () = {
            let mut i = 0;
            $(
                assert!($ty::$variant as usize == i, "api_names! lists the variants out of declaration order");
                i += 1;
            )+
            let _ = i;
        };
    };
}

pub(crate) use api_names;

#[cfg(test)]
mod tests {
    /// For every user of [`api_names!`]: each variant's name is its serde name (for the
    /// serialised types) and reads back as the variant.
    macro_rules! check {
        (serde: $($ty:ty),+; plain: $($plain:ty),+) => {
            $(
                for v in <$ty>::ALL {
                    assert_eq!(serde_json::to_value(v).unwrap(), v.name(), "{v:?}");
                    assert_eq!(<$ty>::from_name(v.name()), Some(v), "{v:?}");
                }
            )+
            $(
                for v in <$plain>::ALL {
                    assert_eq!(<$plain>::from_name(v.name()), Some(v), "{v:?}");
                }
            )+
        };
    }

    #[test]
    fn api_names_are_the_serde_names_and_read_back() {
        use crate::calibrate::Reading;
        use crate::inverse::Ending;
        use crate::model::{
            analysis::Class, analysis::ModeKind, contact::StandError, crawl::FailureKind, design::PointId,
            friction::AnchorRule, options::EdgeHold, options::InflationRule, options::NChangeRule,
        };
        use crate::{store::JobStatus, store::Order, sweep::FailureCode};
        check!(serde: ModeKind, Class, StandError, FailureKind, PointId, AnchorRule, EdgeHold, InflationRule, NChangeRule, Reading, Ending, FailureCode, JobStatus; plain: Order);
    }

    #[test]
    fn from_name_takes_nothing_but_a_name() {
        use crate::model::analysis::Class;
        for name in ["", "Straight_Only", "straight only", " straight_only", "straight_only ", "StraightOnly"] {
            assert_eq!(Class::from_name(name), None, "{name:?}");
        }
        assert_eq!(Class::from_name("straight_only"), Some(Class::StraightOnly));
    }
}
