//! The shader's declarations written once, in Rust: a struct the kernel
//! shares with `shaders/flight.wgsl` is declared with `wgsl_struct!`,
//! which defines the Rust struct and records its fields with their WGSL
//! types; `backend::wgsl_prelude` emits them (with the shared constants) as
//! `shaders/generated.wgsl`, which the shader is compiled after. Only the
//! function bodies are mirrored by hand.

/// A Rust type with a WGSL spelling.
pub trait WgslType {
    fn wgsl() -> String;
}

impl WgslType for f32 {
    fn wgsl() -> String {
        "f32".into()
    }
}

impl WgslType for u32 {
    fn wgsl() -> String {
        "u32".into()
    }
}

impl<T: WgslType, const N: usize> WgslType for [T; N] {
    fn wgsl() -> String {
        format!("array<{}, {N}>", T::wgsl())
    }
}

/// A struct declared once for both sides.
pub trait WgslStruct {
    /// The struct's name (the same in Rust and WGSL).
    const NAME: &'static str;
    /// Field names and WGSL types, in declaration order.
    fn fields() -> Vec<(&'static str, String)>;
    /// The WGSL declaration.
    fn declaration() -> String {
        let mut s = format!("struct {} {{\n", Self::NAME);
        for (name, ty) in Self::fields() {
            s += &format!("    {name}: {ty},\n");
        }
        s + "}\n"
    }
}

/// `wgsl_struct!`: declares a `#[repr(C)]` struct and its [`WgslStruct`] description in one
/// place. A field's WGSL type follows from its Rust type (`f32`, `u32`,
/// arrays of them) unless given after `=>` (e.g. `"vec4<f32>"`, whose
/// 16-byte alignment the Rust side matches by its field order; the naga
/// layout test in tests/gpu.rs checks every offset).
#[doc(hidden)]
#[macro_export]
macro_rules! __wgsl_struct {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( $(#[$fmeta:meta])* pub $field:ident : $ty:ty $(=> $wgsl:literal)? ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[repr(C)]
        pub struct $name {
            $( $(#[$fmeta])* pub $field: $ty ),*
        }

        impl $crate::kernel::wgsl::WgslStruct for $name {
            const NAME: &'static str = stringify!($name);
            fn fields() -> Vec<(&'static str, String)> {
                vec![$( (stringify!($field), {
                    let given: Option<&str> = None $(.or(Some($wgsl)))?;
                    given.map_or_else(<$ty as $crate::kernel::wgsl::WgslType>::wgsl, String::from)
                }) ),*]
            }
        }
    };
}
/// See [`__wgsl_struct`](crate::__wgsl_struct): used as
/// `crate::kernel::wgsl::wgsl_struct! { … }`.
pub use crate::__wgsl_struct as wgsl_struct;
