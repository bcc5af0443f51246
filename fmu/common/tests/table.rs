//! The variable table: both standards' views, arrays and their FMI 2.0 scalar views,
//! structural resizing, and the serialized values.

use uav_erg_fmu_common::bytes::Reader;
use uav_erg_fmu_common::{variables, Standard, Values, Variable as V};

variables! {
    enum R: Float64 {
        X = V::input("x", "m", 1.5, "a scalar"),
        A = V::param_array("a", "m", &[1.0, 2.0, 3.0, 4.0], I::N as u32, 2, "an n x 2 array"),
        A1 = V::param("a1_0", "m", 1.0, "a[0][0] in FMI 2.0").element_of(R::A as u32, 0),
        A2 = V::param("a1_1", "m", 2.0, "a[0][1]").element_of(R::A as u32, 1),
        A3 = V::param("a2_0", "m", 3.0, "a[1][0]").element_of(R::A as u32, 2),
    }
}

// the FMI 2.0 spelling of the kinds still works
variables! {
    enum I: Integer {
        N = V::int_param("n", 2, "rows of a").range(0.0, 2.0).structural(10.0),
    }
}

#[test]
fn each_standard_sees_its_rows() {
    let names = |std| {
        R::TABLE
            .iter()
            .filter(|v| v.in_standard(std))
            .map(|v| v.name)
            .collect::<Vec<_>>()
    };
    assert_eq!(names(Standard::Fmi2), ["x", "a1_0", "a1_1", "a2_0"]);
    assert_eq!(names(Standard::Fmi3), ["x", "a"]);
    // the structural parameter's bounds differ by standard
    assert_eq!(I::TABLE[0].bounds(Standard::Fmi2), Some((0.0, 2.0)));
    assert_eq!(I::TABLE[0].bounds(Standard::Fmi3), Some((0.0, 10.0)));
    assert!(I::TABLE[0].reject(3.0, Standard::Fmi2).is_some());
    assert!(I::TABLE[0].reject(3.0, Standard::Fmi3).is_none());
}

#[test]
fn fmi2_views_read_and_write_the_array() {
    let mut v = Values::start(R::TABLE, I::TABLE, Standard::Fmi2);
    assert_eq!(v.array(R::A), [1.0, 2.0, 3.0]); // as far as the views reach
    v.set_real(&R::TABLE[R::A3 as usize], 7.0);
    assert_eq!(v.array(R::A), [1.0, 2.0, 7.0]);
    assert_eq!(v.get_real(&R::TABLE[R::A3 as usize]), 7.0);
    assert_eq!(v[R::X], 1.5);
}

#[test]
fn fmi3_arrays_follow_their_structural_parameter() {
    let mut v = Values::start(R::TABLE, I::TABLE, Standard::Fmi3);
    assert_eq!(v.array(R::A), [1.0, 2.0, 3.0, 4.0]);
    v[I::N] = 3;
    v.resize_arrays(R::TABLE);
    assert_eq!(v.array(R::A), [1.0, 2.0, 3.0, 4.0, 0.0, 0.0]);
    v[I::N] = 1;
    v.resize_arrays(R::TABLE);
    assert_eq!(v.array(R::A), [1.0, 2.0]);
    assert!(v.array(R::X).is_empty());
}

#[test]
fn values_round_trip_through_bytes_and_reject_other_tables() {
    let mut v = Values::start(R::TABLE, I::TABLE, Standard::Fmi3);
    v[I::N] = 4;
    v.resize_arrays(R::TABLE);
    let mut b = Vec::new();
    v.save(&mut b);
    let back = Values::load(&mut Reader::new(&b), R::TABLE, I::TABLE).unwrap();
    assert_eq!(back, v);
    let e = Values::load(&mut Reader::new(&b), &R::TABLE[..2], I::TABLE).unwrap_err();
    assert!(e.contains("Float64 values"), "{e}");
    let e = Values::load(&mut Reader::new(&b[..b.len() - 3]), R::TABLE, I::TABLE).unwrap_err();
    assert!(e.contains("truncated"), "{e}");
}
