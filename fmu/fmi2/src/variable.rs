//! The variable table: one `Variable` per FMI ScalarVariable. Each model declares its
//! table once with [`variables!`](crate::variables), which numbers the value
//! references (the enum discriminants) and gives typed access into [`Values`]; the
//! same table drives `fmi2Get*`/`fmi2Set*`, the start values, the validation of
//! set values and `modelDescription.xml`.

/// FMI base type of a variable. Only Real and Integer are used by these FMUs
/// (Boolean and String calls are exported and answer for an empty table).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Real,
    Integer,
}

/// FMI 2.0 causality (the subset these FMUs use).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// A parameter (variability fixed, initial exact): settable before
    /// `fmi2ExitInitializationMode` only.
    Parameter,
    /// An input: settable in every state before `fmi2Terminate`, held between steps.
    Input,
    /// An output (initial calculated): computed by the model.
    Output,
}

/// FMI 2.0 variability (the subset these FMUs use).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    Fixed,
    Discrete,
    Continuous,
}

/// One ScalarVariable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variable {
    pub name: &'static str,
    /// Value reference: index within the variables of the same [`Kind`].
    pub vr: u32,
    pub kind: Kind,
    pub causality: Causality,
    pub variability: Variability,
    /// Unit name (declared in UnitDefinitions); "" for none.
    pub unit: &'static str,
    /// Start value (parameters and inputs); outputs have none (initial = calculated).
    pub start: Option<f64>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub description: &'static str,
}

impl Variable {
    const fn new(
        name: &'static str,
        kind: Kind,
        causality: Causality,
        variability: Variability,
        unit: &'static str,
        start: Option<f64>,
        description: &'static str,
    ) -> Variable {
        Variable {
            name,
            vr: u32::MAX,
            kind,
            causality,
            variability,
            unit,
            start,
            min: None,
            max: None,
            description,
        }
    }

    /// A Real parameter (variability fixed).
    pub const fn param(
        name: &'static str,
        unit: &'static str,
        start: f64,
        description: &'static str,
    ) -> Variable {
        Variable::new(
            name,
            Kind::Real,
            Causality::Parameter,
            Variability::Fixed,
            unit,
            Some(start),
            description,
        )
    }

    /// A Real input (variability continuous).
    pub const fn input(
        name: &'static str,
        unit: &'static str,
        start: f64,
        description: &'static str,
    ) -> Variable {
        Variable::new(
            name,
            Kind::Real,
            Causality::Input,
            Variability::Continuous,
            unit,
            Some(start),
            description,
        )
    }

    /// A Real output that varies continuously between communication points.
    pub const fn output(
        name: &'static str,
        unit: &'static str,
        description: &'static str,
    ) -> Variable {
        Variable::new(
            name,
            Kind::Real,
            Causality::Output,
            Variability::Continuous,
            unit,
            None,
            description,
        )
    }

    /// A Real output that changes only at communication points (a sampled, held value).
    pub const fn held_output(
        name: &'static str,
        unit: &'static str,
        description: &'static str,
    ) -> Variable {
        Variable::new(
            name,
            Kind::Real,
            Causality::Output,
            Variability::Discrete,
            unit,
            None,
            description,
        )
    }

    /// An Integer parameter.
    pub const fn int_param(name: &'static str, start: i32, description: &'static str) -> Variable {
        Variable::new(
            name,
            Kind::Integer,
            Causality::Parameter,
            Variability::Fixed,
            "",
            Some(start as f64),
            description,
        )
    }

    /// An Integer output (variability discrete).
    pub const fn int_output(name: &'static str, description: &'static str) -> Variable {
        Variable::new(
            name,
            Kind::Integer,
            Causality::Output,
            Variability::Discrete,
            "",
            None,
            description,
        )
    }

    /// Restrict set values to [min, max] (checked by `fmi2Set*`, written to the XML).
    pub const fn range(mut self, min: f64, max: f64) -> Variable {
        self.min = Some(min);
        self.max = Some(max);
        self
    }

    /// Used by [`variables!`](crate::variables): assign the value reference and check
    /// the kind at compile time.
    pub const fn with_vr(mut self, vr: u32, kind: Kind) -> Variable {
        let same = matches!(
            (self.kind, kind),
            (Kind::Real, Kind::Real) | (Kind::Integer, Kind::Integer)
        );
        if !same {
            panic!("variable kind does not match its table");
        }
        self.vr = vr;
        self
    }

    /// Why `value` may not be stored in this variable, if it may not.
    pub fn reject(&self, value: f64) -> Option<String> {
        if !value.is_finite() {
            return Some(format!("`{}` = {value}: must be finite", self.name));
        }
        if let (Some(lo), Some(hi)) = (self.min, self.max) {
            if !(lo..=hi).contains(&value) {
                return Some(format!(
                    "`{}` = {value}: must lie in [{lo}, {hi}]",
                    self.name
                ));
            }
        }
        None
    }
}

/// The values of all variables of one instance, indexed by value reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Values {
    pub real: Vec<f64>,
    pub integer: Vec<i32>,
}

impl Values {
    /// Start values (outputs start at 0 until the model computes them).
    pub fn start(reals: &[Variable], integers: &[Variable]) -> Values {
        Values {
            real: reals.iter().map(|v| v.start.unwrap_or(0.0)).collect(),
            integer: integers
                .iter()
                .map(|v| v.start.unwrap_or(0.0) as i32)
                .collect(),
        }
    }
}

/// Declare a model's Real or Integer variables once: an enum whose discriminants are
/// the value references, `Enum::TABLE` (the [`Variable`]s in that order) and
/// `Values[Enum::X]` indexing.
///
/// ```
/// uav_erg_fmi2::variables! {
///     pub enum R: Real {
///         M = uav_erg_fmi2::Variable::param("m", "kg", 2.0, "mass"),
///         Y = uav_erg_fmi2::Variable::output("y", "m", "position"),
///     }
/// }
/// let v = uav_erg_fmi2::Values::start(R::TABLE, &[]);
/// assert_eq!(v[R::M], 2.0);
/// assert_eq!(R::TABLE[1].vr, 1);
/// ```
#[macro_export]
macro_rules! variables {
    ($(#[$m:meta])* $vis:vis enum $name:ident : Real { $($(#[$vm:meta])* $var:ident = $spec:expr),* $(,)? }) => {
        $crate::variables!(@enum Real $(#[$m])* $vis $name { $($(#[$vm])* $var = $spec),* });
        impl ::core::ops::Index<$name> for $crate::Values {
            type Output = f64;
            #[inline]
            fn index(&self, v: $name) -> &f64 { &self.real[v as usize] }
        }
        impl ::core::ops::IndexMut<$name> for $crate::Values {
            #[inline]
            fn index_mut(&mut self, v: $name) -> &mut f64 { &mut self.real[v as usize] }
        }
    };
    ($(#[$m:meta])* $vis:vis enum $name:ident : Integer { $($(#[$vm:meta])* $var:ident = $spec:expr),* $(,)? }) => {
        $crate::variables!(@enum Integer $(#[$m])* $vis $name { $($(#[$vm])* $var = $spec),* });
        impl ::core::ops::Index<$name> for $crate::Values {
            type Output = i32;
            #[inline]
            fn index(&self, v: $name) -> &i32 { &self.integer[v as usize] }
        }
        impl ::core::ops::IndexMut<$name> for $crate::Values {
            #[inline]
            fn index_mut(&mut self, v: $name) -> &mut i32 { &mut self.integer[v as usize] }
        }
    };
    (@enum $kind:ident $(#[$m:meta])* $vis:vis $name:ident { $($(#[$vm:meta])* $var:ident = $spec:expr),* }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        #[repr(u32)]
        #[allow(non_camel_case_types)]
        $vis enum $name { $($(#[$vm])* $var),* }
        impl $name {
            /// The variables, in value-reference order.
            pub const TABLE: &'static [$crate::Variable] =
                &[$( $spec.with_vr($name::$var as u32, $crate::Kind::$kind) ),*];
            /// Every variable of this table.
            pub const ALL: &'static [$name] = &[$($name::$var),*];
        }
    };
}
