//! The pack benchmark scene (shared/peers): built at its exact static equilibrium with periodic
//! sides, it stays at rest, and its contact census matches the lattice's (and LAMMPS's).

use dem::prelude::*;
use dem::scenes::{lattice_pack, PackCensus};

#[test]
fn pack_stays_at_rest_with_the_lattice_census() {
    let mut s3 = lattice_pack::<D3>([6, 5, 4], true).unwrap();
    let mut s2 = lattice_pack::<D2>([10, 6, 1], true).unwrap();
    s3.run(2000).unwrap();
    s2.run(2000).unwrap();
    let (c3, c2) = (PackCensus::of(&s3), PackCensus::of(&s2));
    assert_eq!(c3.floor, 30);
    assert!((c3.per_particle - (6.0 - 2.0 / 4.0)).abs() < 1e-12, "{c3:?}");
    assert_eq!(c3, PackCensus::expected([6, 5, 4], 3));
    assert_eq!(c2.floor, 10);
    assert!((c2.per_particle - (4.0 - 2.0 / 6.0)).abs() < 1e-12, "{c2:?}");
    assert_eq!(c2, PackCensus::expected([10, 6, 1], 2));
    for (ke, n) in [(s3.world.kinetic_energy(), 120.0), (s2.world.kinetic_energy(), 60.0)] {
        assert!(ke / n < 1e-12, "kinetic energy per particle {}", ke / n);
    }
    // Static equilibrium: no particle carries an unbalanced force, and none has drifted.
    let r = s3.unbalanced_force_ratio().expect("forces recorded");
    assert!(r.max_ratio < 1e-6, "{r:?}");
    let p = s3.world.particles();
    assert!(p.position().iter().all(|x| x.x > 0.0 && x.x < 6.0 * 0.999 && x.y > 0.0));
}

#[test]
fn a_period_too_short_for_the_interaction_range_is_refused() {
    // Three discs across: a period of 2.997 is shorter than three ranges of 1.1.
    let err = lattice_pack::<D2>([3, 4, 1], false).and_then(|mut s| {
        s.run(1).map_err(|e| match e {
            StepError::Input(e) => e,
            other => panic!("{other}"),
        })
    });
    match err {
        Err(InputError::InvalidShape { what, detail }) => {
            assert_eq!(what, "periodic box");
            assert!(detail.contains("along axis 0"), "{detail}");
        }
        other => panic!("{other:?}"),
    }
}
