//! Stable names of saved types, for restart files.
//!
//! A restart file records what it holds by name, so that a file of one scene is refused when
//! loaded as another before anything is decoded. The name is declared by each type, not taken
//! from the compiler (`std::any::type_name` may change with the compiler or a module's
//! path, and would then refuse every older file), and composed from the parts: a simulation
//! of spheres with linear contacts is `simulation<3d, contact<3d, linear>>`. A stage or law
//! written outside the workspace declares its own name to be saved.

use crate::dim::Dim;

/// The name under which a type is saved; it must not change while the saved form does not.
pub trait FormatName {
    /// The name, e.g. `contact<2d, linear>`.
    fn format_name() -> String;
}

impl FormatName for crate::D2 {
    fn format_name() -> String {
        "2d".into()
    }
}

impl FormatName for crate::D3 {
    fn format_name() -> String {
        "3d".into()
    }
}

impl FormatName for () {
    fn format_name() -> String {
        "()".into()
    }
}

macro_rules! tuple_name {
    ($($name:ident),+) => {
        impl<$($name: FormatName),+> FormatName for ($($name,)+) {
            fn format_name() -> String {
                let names: Vec<String> = vec![$($name::format_name()),+];
                format!("({})", names.join(", "))
            }
        }
    };
}
tuple_name!(A);
tuple_name!(A, B);
tuple_name!(A, B, C);
tuple_name!(A, B, C, E);

impl<S: FormatName + ?Sized> FormatName for Box<S> {
    fn format_name() -> String {
        S::format_name()
    }
}

impl<D: Dim> FormatName for crate::World<D> {
    fn format_name() -> String {
        format!("world<{}>", D::format_name())
    }
}

impl<D: Dim, S: crate::ForceStage<D> + FormatName> FormatName for crate::Simulation<D, S> {
    fn format_name() -> String {
        format!("simulation<{}, {}>", D::format_name(), S::format_name())
    }
}

impl<D: Dim> FormatName for crate::AnchorSprings<D> {
    fn format_name() -> String {
        format!("anchor-springs<{}>", D::format_name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{AnchorSprings, Simulation, D2, D3};

    #[test]
    fn names_compose_from_the_parts() {
        assert_eq!(
            <Simulation<D2, (AnchorSprings<D2>, ())>>::format_name(),
            "simulation<2d, (anchor-springs<2d>, ())>"
        );
        assert_eq!(<Box<AnchorSprings<D3>>>::format_name(), "anchor-springs<3d>");
        assert_eq!(<crate::World<D3>>::format_name(), "world<3d>");
    }
}
