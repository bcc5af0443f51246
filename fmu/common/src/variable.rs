//! The variable table: one `Variable` per model variable. Each model declares its
//! table once with [`variables!`](crate::variables), which numbers the value
//! references (the enum discriminants) and gives typed access into [`Values`]; the
//! same table drives `fmi2Get*`/`fmi2Set*` and `fmi3Get*`/`fmi3Set*`, the start
//! values, the validation of set values and both `modelDescription.xml` files.
//!
//! Decisions:
//! - A row is seen by both standards unless it says otherwise: an [`Array`] row
//!   (FMI 3.0 array variable whose length is a structural parameter) is FMI 3.0 only;
//!   an [`element_of`](Variable::element_of) row (an FMI 2.0 scalar that is one
//!   element of such an array, e.g. `wall1_c_x` = `wall_c[0]`) is FMI 2.0 only. The
//!   model reads the array either way.
//! - An Integer row marked [`structural`](Variable::structural) is an FMI 2.0 Integer
//!   parameter and an FMI 3.0 `UInt64` structural parameter (settable in
//!   Configuration Mode only, it sizes the arrays that name it).

/// FMI base type of a variable's storage (FMI 3.0 names). Only Float64 and Int32 are
/// stored by these FMUs (an Int32 row marked structural is a UInt64 in FMI 3.0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Float64,
    Int32,
}

/// Which standard a view of the table is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Standard {
    Fmi2,
    Fmi3,
}

/// Causality (the subset these FMUs use).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// A parameter (variability fixed, initial exact): settable before
    /// `ExitInitializationMode` only.
    Parameter,
    /// An input: settable in every state before `Terminate`, held between steps.
    Input,
    /// An output (initial calculated): computed by the model.
    Output,
}

/// Variability (the subset these FMUs use).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    Fixed,
    Discrete,
    Continuous,
}

/// The shape of an FMI 3.0 array variable: `[n]` (`width` 1) or `[n, width]`, `n`
/// the value of the structural parameter `count` (a value reference in the Integer
/// table). Stored row-major, `n * width` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Array {
    pub count: u32,
    pub width: u32,
}

/// One variable (an FMI 2.0 ScalarVariable, an FMI 3.0 scalar or array variable).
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
    /// FMI 3.0 only: an array of this shape (then `array_start` is its start value).
    pub array: Option<Array>,
    pub array_start: &'static [f64],
    /// FMI 2.0 only: this scalar is element `.1` of the array row with value reference `.0`.
    pub element_of: Option<(u32, u32)>,
    /// An FMI 3.0 structural parameter (UInt64) with this largest value.
    pub structural_max: Option<f64>,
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
            array: None,
            array_start: &[],
            element_of: None,
            structural_max: None,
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
            Kind::Float64,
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
            Kind::Float64,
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
            Kind::Float64,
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
            Kind::Float64,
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
            Kind::Int32,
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
            Kind::Int32,
            Causality::Output,
            Variability::Discrete,
            "",
            None,
            description,
        )
    }

    /// An FMI 3.0 Float64 array parameter of shape `[count, width]` (`count` the value
    /// reference of a structural Integer row), start value `start` (row-major, for
    /// the structural parameter's start value).
    pub const fn param_array(
        name: &'static str,
        unit: &'static str,
        start: &'static [f64],
        count: u32,
        width: u32,
        description: &'static str,
    ) -> Variable {
        let mut v = Variable::new(
            name,
            Kind::Float64,
            Causality::Parameter,
            Variability::Fixed,
            unit,
            None,
            description,
        );
        v.array = Some(Array { count, width });
        v.array_start = start;
        v
    }

    /// An FMI 2.0 scalar that is element `index` (row-major) of the array row `array`.
    pub const fn element_of(mut self, array: u32, index: u32) -> Variable {
        self.element_of = Some((array, index));
        self
    }

    /// An FMI 3.0 structural parameter (UInt64) of at most `max` (FMI 2.0 keeps its
    /// [`range`](Variable::range)).
    pub const fn structural(mut self, max: f64) -> Variable {
        self.structural_max = Some(max);
        self
    }

    /// Does the table's view for `std` show this row?
    pub const fn in_standard(&self, std: Standard) -> bool {
        match std {
            Standard::Fmi2 => self.array.is_none(),
            Standard::Fmi3 => self.element_of.is_none(),
        }
    }

    /// The [min, max] that set values must lie in under `std`, if any.
    pub fn bounds(&self, std: Standard) -> Option<(f64, f64)> {
        match (std, self.structural_max) {
            (Standard::Fmi3, Some(max)) => Some((0.0, max)),
            _ => self.min.zip(self.max),
        }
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
            (Kind::Float64, Kind::Float64) | (Kind::Int32, Kind::Int32)
        );
        if !same {
            panic!("variable kind does not match its table");
        }
        self.vr = vr;
        self
    }

    /// Why `value` may not be stored in this variable under `std`, if it may not.
    pub fn reject(&self, value: f64, std: Standard) -> Option<String> {
        if !value.is_finite() {
            return Some(format!("`{}` = {value}: must be finite", self.name));
        }
        if let Some((lo, hi)) = self.bounds(std) {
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

/// The values of all variables of one instance, indexed by value reference (arrays:
/// `arrays[vr]`, empty for scalar rows).
#[derive(Debug, Clone, PartialEq)]
pub struct Values {
    pub real: Vec<f64>,
    pub integer: Vec<i32>,
    pub arrays: Vec<Vec<f64>>,
}

impl Values {
    /// Start values for `std` (outputs start at 0 until the model computes them). FMI
    /// 3.0 arrays start at their `array_start`; under FMI 2.0 an array holds as many
    /// elements as its `element_of` scalars reach, each at that scalar's start.
    pub fn start(reals: &[Variable], integers: &[Variable], std: Standard) -> Values {
        let mut v = Values {
            real: reals.iter().map(|v| v.start.unwrap_or(0.0)).collect(),
            integer: integers
                .iter()
                .map(|v| v.start.unwrap_or(0.0) as i32)
                .collect(),
            arrays: reals
                .iter()
                .map(|v| match std {
                    Standard::Fmi3 => v.array_start.to_vec(),
                    Standard::Fmi2 => Vec::new(),
                })
                .collect(),
        };
        if std == Standard::Fmi2 {
            for s in reals {
                if let Some((a, i)) = s.element_of {
                    let arr = &mut v.arrays[a as usize];
                    if arr.len() <= i as usize {
                        arr.resize(i as usize + 1, 0.0);
                    }
                    arr[i as usize] = s.start.unwrap_or(0.0);
                }
            }
        }
        v
    }

    /// The value of the scalar Float64 row `var` (an `element_of` row reads its array).
    pub fn get_real(&self, var: &Variable) -> f64 {
        match var.element_of {
            Some((a, i)) => self.arrays[a as usize]
                .get(i as usize)
                .copied()
                .unwrap_or(0.0),
            None => self.real[var.vr as usize],
        }
    }

    /// Store `x` in the scalar Float64 row `var` (an `element_of` row writes its array).
    pub fn set_real(&mut self, var: &Variable, x: f64) {
        match var.element_of {
            Some((a, i)) => {
                if let Some(e) = self.arrays[a as usize].get_mut(i as usize) {
                    *e = x;
                }
            }
            None => self.real[var.vr as usize] = x,
        }
    }

    /// The elements of the array row `var` (row-major; empty for a scalar row).
    pub fn array(&self, var: impl Into<usize>) -> &[f64] {
        self.arrays.get(var.into()).map_or(&[], |a| a.as_slice())
    }

    /// Size every array row to its structural parameter's value (FMI 3.0, after a
    /// structural parameter was set): kept elements stay, new ones are 0.
    pub fn resize_arrays(&mut self, reals: &[Variable]) {
        for v in reals {
            if let Some(a) = v.array {
                let n = self.integer[a.count as usize].max(0) as usize * a.width as usize;
                self.arrays[v.vr as usize].resize(n, 0.0);
            }
        }
    }

    /// Append every value (for a serialized FMU state).
    pub fn save(&self, out: &mut Vec<u8>) {
        use crate::bytes::{put_f64, put_i32, put_u32};
        put_u32(out, self.real.len() as u32);
        for x in &self.real {
            put_f64(out, *x);
        }
        put_u32(out, self.integer.len() as u32);
        for x in &self.integer {
            put_i32(out, *x);
        }
        put_u32(out, self.arrays.len() as u32);
        for a in &self.arrays {
            put_u32(out, a.len() as u32);
            for x in a {
                put_f64(out, *x);
            }
        }
    }

    /// Read the values of [`Values::save`] for a model with these tables.
    pub fn load(
        r: &mut crate::bytes::Reader,
        reals: &[Variable],
        integers: &[Variable],
    ) -> Result<Values, String> {
        let n = r.u32()? as usize;
        if n != reals.len() {
            return Err(format!(
                "serialized state has {n} Float64 values, the FMU {}",
                reals.len()
            ));
        }
        let real = (0..n).map(|_| r.f64()).collect::<Result<Vec<_>, _>>()?;
        let n = r.u32()? as usize;
        if n != integers.len() {
            return Err(format!(
                "serialized state has {n} Integer values, the FMU {}",
                integers.len()
            ));
        }
        let integer = (0..n).map(|_| r.i32()).collect::<Result<Vec<_>, _>>()?;
        let n = r.u32()? as usize;
        if n != reals.len() {
            return Err(format!(
                "serialized state has {n} arrays, the FMU {} Float64 rows",
                reals.len()
            ));
        }
        let mut arrays = Vec::with_capacity(n);
        for _ in 0..n {
            let k = r.u32()? as usize;
            if k > r.remaining() / 8 {
                return Err(format!(
                    "serialized state: an array of {k} values is truncated"
                ));
            }
            arrays.push((0..k).map(|_| r.f64()).collect::<Result<Vec<_>, _>>()?);
        }
        Ok(Values {
            real,
            integer,
            arrays,
        })
    }
}

/// Declare a model's Real or Integer variables once: an enum whose discriminants are
/// the value references, `Enum::TABLE` (the [`Variable`]s in that order) and
/// `Values[Enum::X]` indexing.
///
/// ```
/// use uav_erg_fmu_common::{variables, Standard, Values, Variable};
/// variables! {
///     pub enum R: Float64 {
///         M = Variable::param("m", "kg", 2.0, "mass"),
///         Y = Variable::output("y", "m", "position"),
///     }
/// }
/// let v = Values::start(R::TABLE, &[], Standard::Fmi3);
/// assert_eq!(v[R::M], 2.0);
/// assert_eq!(R::TABLE[1].vr, 1);
/// ```
#[macro_export]
macro_rules! variables {
    // FMI 2.0 spellings of the table kinds (tables written before the FMI 3.0 names)
    ($(#[$m:meta])* $vis:vis enum $name:ident : Real { $($body:tt)* }) => {
        $crate::variables!($(#[$m])* $vis enum $name : Float64 { $($body)* });
    };
    ($(#[$m:meta])* $vis:vis enum $name:ident : Integer { $($body:tt)* }) => {
        $crate::variables!($(#[$m])* $vis enum $name : Int32 { $($body)* });
    };
    ($(#[$m:meta])* $vis:vis enum $name:ident : Float64 { $($(#[$vm:meta])* $var:ident = $spec:expr),* $(,)? }) => {
        $crate::variables!(@enum Float64 $(#[$m])* $vis $name { $($(#[$vm])* $var = $spec),* });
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
    ($(#[$m:meta])* $vis:vis enum $name:ident : Int32 { $($(#[$vm:meta])* $var:ident = $spec:expr),* $(,)? }) => {
        $crate::variables!(@enum Int32 $(#[$m])* $vis $name { $($(#[$vm])* $var = $spec),* });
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
        impl ::core::convert::From<$name> for usize {
            #[inline]
            fn from(v: $name) -> usize { v as usize }
        }
    };
}
