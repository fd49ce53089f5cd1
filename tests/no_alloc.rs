//! After `Data::new` and one warm-up call, the dynamics algorithms perform
//! no heap allocation.
//!
//! A counting global allocator wraps the system allocator; it counts
//! allocations (`alloc`, `alloc_zeroed`, `realloc`) only while the current
//! thread has switched counting on, so the test harness's own threads do
//! not interfere. The file holds a single `#[test]` so that nothing else
//! runs in this process meanwhile.

mod common;

use common::{inertial, joint, link, robot};
use flexjoint::model::{
    aba, base_regressor, coriolis_matrix, crba, forward_kinematics, gravity, kinetic_energy,
    potential_energy, regressor, regressor_products, rnea, BaseParameters, Data, GravityTerm,
    Model, SplitMix64,
};
use flexjoint_testkit::allocations_during as allocations;
use nalgebra::DVector;

flexjoint_testkit::count_allocations!();

/// A 7-DoF serial arm with alternating axes, rpy origins and a fixed tool.
fn chain7() -> Model {
    let mut el = vec![link("base", None)];
    for i in 1..=7 {
        let m = 4.0 - 0.4 * f64::from(i);
        el.push(link(
            &format!("l{i}"),
            Some(&inertial(
                m,
                [0.0, 0.02, 0.12],
                [0.1, 0.0, 0.2],
                [0.03 * m, 0.001, 0.0, 0.03 * m, 0.0, 0.01 * m],
            )),
        ));
        let parent = if i == 1 {
            "base".to_owned()
        } else {
            format!("l{}", i - 1)
        };
        let (rpy, axis) = if i % 2 == 0 {
            ([std::f64::consts::FRAC_PI_2, 0.0, 0.0], [0.0, 0.0, 1.0])
        } else {
            ([-std::f64::consts::FRAC_PI_2, 0.0, 0.1], [0.0, 0.3, 1.0])
        };
        el.push(joint(
            &format!("q{i}"),
            "revolute",
            &parent,
            &format!("l{i}"),
            [0.0, 0.0, 0.25],
            rpy,
            axis,
        ));
    }
    el.push(link(
        "tool",
        Some(&inertial(
            0.3,
            [0.0, 0.0, 0.05],
            [0.0; 3],
            [0.001, 0.0, 0.0, 0.001, 0.0, 0.0005],
        )),
    ));
    el.push(joint(
        "flange",
        "fixed",
        "l7",
        "tool",
        [0.0, 0.0, 0.1],
        [0.0, 0.0, 0.5],
        [1.0, 0.0, 0.0],
    ));
    Model::from_urdf_str(&robot("chain7", &el), "chain7.urdf").unwrap()
}

/// A tree: a torso joint carrying two arms of two joints each (one
/// prismatic) and a head joint.
fn tree() -> Model {
    let i = |m: f64| {
        inertial(
            m,
            [0.05, 0.0, 0.1],
            [0.0, 0.3, 0.0],
            [0.02 * m, 0.0, 0.001, 0.02 * m, 0.0, 0.01 * m],
        )
    };
    let el = vec![
        link("base", None),
        link("torso", Some(&i(10.0))),
        link("la1", Some(&i(2.0))),
        link("la2", Some(&i(1.0))),
        link("ra1", Some(&i(2.0))),
        link("ra2", Some(&i(1.0))),
        link("head", Some(&i(1.5))),
        joint(
            "waist",
            "continuous",
            "base",
            "torso",
            [0.0, 0.0, 0.5],
            [0.0; 3],
            [0.0, 0.0, 1.0],
        ),
        joint(
            "ls",
            "revolute",
            "torso",
            "la1",
            [0.0, 0.2, 0.4],
            [0.3, 0.0, 0.0],
            [0.0, 1.0, 0.0],
        ),
        joint(
            "le",
            "prismatic",
            "la1",
            "la2",
            [0.0, 0.0, -0.3],
            [0.0; 3],
            [0.0, 0.0, -1.0],
        ),
        joint(
            "rs",
            "revolute",
            "torso",
            "ra1",
            [0.0, -0.2, 0.4],
            [-0.3, 0.0, 0.0],
            [0.0, 1.0, 0.0],
        ),
        joint(
            "re",
            "revolute",
            "ra1",
            "ra2",
            [0.0, 0.0, -0.3],
            [0.0, 0.2, 0.0],
            [1.0, 0.0, 0.0],
        ),
        joint(
            "neck",
            "revolute",
            "torso",
            "head",
            [0.0, 0.0, 0.6],
            [0.0; 3],
            [0.2, 0.0, 1.0],
        ),
    ];
    Model::from_urdf_str(&robot("tree", &el), "tree.urdf").unwrap()
}

fn check_model(model: &Model) {
    let n = model.dof();
    let base = BaseParameters::compute(model).unwrap();
    let mut data = Data::new(model);
    let mut rng = SplitMix64(21);
    let mut q = DVector::zeros(n);
    let mut v = DVector::zeros(n);
    let mut vr = DVector::zeros(n);
    let mut a = DVector::zeros(n);
    let pi = model.inertial_parameters();
    let mut yt_r = DVector::zeros(10 * n);
    // warm-up: one call of each (base_regressor sizes its buffer here)
    rnea(model, &mut data, &q, &v, &a).unwrap();
    crba(model, &mut data, &q).unwrap();
    let armature = DVector::from_element(n, 0.5);
    aba(model, &mut data, &q, &v, &a, &armature).unwrap();
    gravity(model, &mut data, &q).unwrap();
    coriolis_matrix(model, &mut data, &q, &v).unwrap();
    regressor(model, &mut data, &q, &v, &vr, &a).unwrap();
    base_regressor(model, &mut data, &base, &q, &v, &vr, &a).unwrap();
    kinetic_energy(model, &mut data, &q, &v).unwrap();
    potential_energy(model, &mut data, &q).unwrap();
    forward_kinematics(model, &mut data, &q).unwrap();

    let mut sink = 0.0;
    for _ in 0..5 {
        for x in [&mut q, &mut v, &mut vr, &mut a] {
            for e in x.iter_mut() {
                *e = rng.uniform(-2.0, 2.0);
            }
        }
        let counts = [
            (
                "rnea",
                allocations(|| sink += rnea(model, &mut data, &q, &v, &a).unwrap()[0]),
            ),
            (
                "crba",
                allocations(|| sink += crba(model, &mut data, &q).unwrap()[(0, 0)]),
            ),
            (
                "aba",
                allocations(|| sink += aba(model, &mut data, &q, &v, &a, &armature).unwrap()[0]),
            ),
            (
                "gravity",
                allocations(|| sink += gravity(model, &mut data, &q).unwrap()[0]),
            ),
            (
                "coriolis_matrix",
                allocations(|| sink += coriolis_matrix(model, &mut data, &q, &v).unwrap()[(0, 0)]),
            ),
            (
                "regressor",
                allocations(|| {
                    sink += regressor(model, &mut data, &q, &v, &vr, &a).unwrap()[(0, 0)]
                }),
            ),
            (
                "regressor_products",
                allocations(|| {
                    let term = GravityTerm::InRegressor;
                    sink += regressor_products(
                        model, &mut data, &q, &v, &vr, &a, &pi, &vr, &mut yt_r, term,
                    )
                    .unwrap()[0]
                }),
            ),
            (
                "base_regressor",
                allocations(|| {
                    sink +=
                        base_regressor(model, &mut data, &base, &q, &v, &vr, &a).unwrap()[(0, 0)]
                }),
            ),
            (
                "kinetic_energy",
                allocations(|| sink += kinetic_energy(model, &mut data, &q, &v).unwrap()),
            ),
            (
                "potential_energy",
                allocations(|| sink += potential_energy(model, &mut data, &q).unwrap()),
            ),
            (
                "forward_kinematics",
                allocations(|| forward_kinematics(model, &mut data, &q).unwrap()),
            ),
        ];
        for (name, count) in counts {
            assert_eq!(count, 0, "{}: {name} allocated {count} times", model.name());
        }
    }
    assert!(sink.is_finite());
}

#[test]
fn dynamics_do_not_allocate_after_warm_up() {
    // the counter counts: a Vec allocates, growing it reallocates
    let n = allocations(|| {
        let mut v: Vec<u64> = std::hint::black_box(Vec::with_capacity(4));
        v.extend(std::hint::black_box(0..100u64));
        std::hint::black_box(&v);
    });
    assert!(
        n >= 2,
        "the counting allocator saw {n} allocations of a growing Vec"
    );
    // and a DVector, as the algorithms would use
    let n = allocations(|| {
        std::hint::black_box(DVector::<f64>::zeros(std::hint::black_box(7)));
    });
    assert_eq!(n, 1);

    let chain = chain7();
    assert_eq!(chain.dof(), 7);
    check_model(&chain);
    let tree = tree();
    assert_eq!(tree.dof(), 6);
    assert!(
        tree.bodies().iter().filter(|b| b.parent == Some(0)).count() >= 3,
        "a branched tree"
    );
    check_model(&tree);
}
