//! [`settings!`](crate::settings!): a settings struct and its descriptors from one list.

/// Writes a settings struct, its `Default`, and its [`Settings`](crate::settings::Settings)
/// implementation (one [`Field`](crate::settings::Field) descriptor per field, `get`, `put`)
/// from one list in which each field is written once: its doc, name, type, default and
/// descriptor.
///
/// ```
/// use ankle_mppi::settings::{Settings, Value, field};
/// ankle_mppi::settings! {
///     /// A gain.
///     #[derive(Debug, Clone, PartialEq)]
///     pub struct Gain {
///         /// Stiffness, N m/rad.
///         pub kp: f64 = 10.0 => field().symbol("Kp").unit("N m/rad").non_negative().sweep(),
///         /// Horizon steps.
///         pub horizon: usize = 3 => field().symbol("T").min(1.0),
///     }
/// }
/// let mut g = Gain::default();
/// assert_eq!(g.get("kp"), Some(Value::Real(10.0)));
/// g.set("horizon", Value::Count(5)).unwrap();
/// assert!(g.set("horizon", Value::Count(0)).is_err());
/// assert_eq!(Gain::FIELDS[0].symbol, "Kp");
/// ```
///
/// Three optional sections follow the fields: `tables { pub sensor: SensorSpec, }` for nested
/// tables (their own settings structs, or anything [`Nested`](crate::settings::Nested)),
/// described as composite fields; `hidden { pub seed: u64 = 0, }` for fields that are no
/// setting of a table (set by the code that builds the struct).
#[macro_export]
macro_rules! settings {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $(
                $(#[doc = $doc:literal])*
                pub $field:ident : $ty:ty = $default:expr => $desc:expr,
            )*
        }
        $(tables {
            $(
                $(#[doc = $tdoc:literal])*
                pub $tfield:ident : $tty:ty,
            )*
        })?
        $(hidden {
            $(
                $(#[doc = $hdoc:literal])*
                pub $hfield:ident : $hty:ty = $hdefault:expr,
            )*
        })?
    ) => {
        $(#[$meta])*
        pub struct $name {
            $( $(#[doc = $doc])* pub $field: $ty, )*
            $($( $(#[doc = $tdoc])* pub $tfield: $tty, )*)?
            $($( $(#[doc = $hdoc])* pub $hfield: $hty, )*)?
        }

        impl Default for $name {
            fn default() -> Self {
                Self {
                    $( $field: $default, )*
                    $($( $tfield: Default::default(), )*)?
                    $($( $hfield: $hdefault, )*)?
                }
            }
        }

        impl $crate::settings::Settings for $name {
            const FIELDS: &'static [$crate::settings::Field] = &[
                $(
                    ($desc).complete(
                        stringify!($field),
                        concat!($($doc, "\n"),*),
                        <$ty as $crate::settings::FieldType>::SHAPE,
                        <$ty as $crate::settings::FieldType>::OPTIONAL,
                        || <$ty as $crate::settings::FieldType>::to_value(&$default),
                    ),
                )*
                $($(
                    $crate::settings::field().complete(
                        stringify!($tfield),
                        concat!($($tdoc, "\n"),*),
                        $crate::settings::Shape::Composite,
                        false,
                        || $crate::settings::Value::Absent,
                    ),
                )*)?
            ];

            fn get(&self, name: &str) -> Option<$crate::settings::Value> {
                match name {
                    $( stringify!($field) => {
                        Some($crate::settings::FieldType::to_value(&self.$field))
                    } )*
                    _ => None,
                }
            }

            fn put(
                &mut self,
                name: &str,
                value: $crate::settings::Value,
            ) -> Result<(), $crate::settings::SettingError> {
                // (A struct of nested tables alone has no field to put the value in.)
                let _ = &value;
                match name {
                    $( stringify!($field) => {
                        self.$field = <$ty as $crate::settings::FieldType>::from_value(value)
                            .ok_or_else(|| $crate::settings::SettingError::WrongType {
                                path: name.to_string(),
                                value: value.to_string(),
                                expected: <$ty as $crate::settings::FieldType>::SHAPE.expected(),
                            })?;
                        Ok(())
                    } )*
                    _ => Err($crate::settings::unknown(Self::FIELDS, "", name)),
                }
            }

            fn nested_mut(&mut self, name: &str) -> Option<&mut dyn $crate::settings::Nested> {
                match name {
                    $($( stringify!($tfield) => Some(&mut self.$tfield), )*)?
                    _ => None,
                }
            }

            fn nested(&self, name: &str) -> Option<&dyn $crate::settings::Nested> {
                match name {
                    $($( stringify!($tfield) => Some(&self.$tfield), )*)?
                    _ => None,
                }
            }
        }

        impl $crate::settings::Nested for $name {
            fn fields(&self) -> &'static [$crate::settings::Field] {
                <Self as $crate::settings::Settings>::FIELDS
            }
            fn read(&mut self, value: &toml::Value) -> Result<(), $crate::settings::SettingError> {
                $crate::settings::read_nested(self, value)
            }
            fn set_path(
                &mut self,
                path: &str,
                value: $crate::settings::Value,
            ) -> Result<(), $crate::settings::SettingError> {
                $crate::settings::set_path(self, path, value)
            }
            fn check(&self) -> Result<(), $crate::settings::SettingError> {
                $crate::settings::check_fields(self)
            }
        }
    };
}
