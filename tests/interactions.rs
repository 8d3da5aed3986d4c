//! A stage written outside the library lists its interactions, and measurement and output
//! see them beside the contacts: two discs apart, held by a tie of the user's own (as a bond
//! would hold them), give the sample the tension the tie carries, and the VTK force network
//! draws the tie.

use dem::contact::measure::{average_stress, Region};
use dem::core::{ForceBuffers, ForceStage, Interaction, Particles, StageContext, StageEnergy, StepError};
use dem::prelude::*;

/// A linear tie between particles 0 and 1 of stiffness `k` and rest length `rest`, keeping
/// its strain energy for the ledger.
struct Tie {
    k: f64,
    rest: f64,
    strain: f64,
}

impl Tie {
    /// The unit vector from 0 to 1 and the force on 1.
    fn force(&self, p: &Particles<D2>) -> (DVec2, DVec2) {
        let d = p.separation(0, 1);
        let n = d / d.length();
        (n, -n * self.k * (d.length() - self.rest))
    }
}

impl ForceStage<D2> for Tie {
    fn accumulate(&mut self, ctx: &StageContext<'_, D2>, out: &mut ForceBuffers<D2>) -> Result<(), StepError> {
        let (_, f) = self.force(ctx.particles);
        out.force[1] += f;
        out.force[0] -= f;
        self.strain = 0.5 * f.length_squared() / self.k;
        Ok(())
    }

    fn energy(&self) -> StageEnergy {
        StageEnergy {
            strain: self.strain,
            ..StageEnergy::default()
        }
    }

    fn interactions(&self, p: &Particles<D2>, each: &mut dyn FnMut(Interaction<D2>)) -> Result<(), InputError> {
        let (normal, force) = self.force(p);
        let x = p.position();
        each(Interaction {
            first: Some(0),
            second: 1,
            point: 0.5 * (x[0] + x[1]),
            normal,
            force,
        });
        Ok(())
    }
}

#[test]
fn measurement_and_output_see_a_user_stage_s_interactions() {
    let mut world = World::new(WorldConfig::<D2>::default()).unwrap();
    world
        .add_particles([
            ParticleDesc::new(DVec2::new(0.0, 0.0), 0.1, 1.0),
            ParticleDesc::new(DVec2::new(0.5, 0.0), 0.1, 1.0),
        ])
        .unwrap();
    let contacts = ContactStage::new(LinearLaw, PairTable::uniform(LinearParams::new(1e4, 1e4, 0.5).unwrap()));
    let tie = Tie {
        k: 100.0,
        rest: 0.4,
        strain: 0.0,
    };
    let mut sim = Simulation::new(world, (contacts, tie));
    sim.set_time_step(TimeStep::Fixed(1e-4)).unwrap();
    sim.step().unwrap();
    let p = sim.world.particles();
    let length = p.separation(0, 1).length();
    let tension = 100.0 * (length - 0.4);
    // The tie pulls both ends towards its middle: sigma_xx = F L / V, tension positive.
    let volume = 2.0;
    let s = average_stress(&sim.stages, p, &Region::Whole { volume }).unwrap();
    let expected = tension * length / volume;
    assert!(
        (s.x_axis.x - expected).abs() < 1e-12 * expected,
        "{} against {expected}",
        s.x_axis.x
    );
    assert!(s.y_axis.y.abs() < 1e-15 && s.x_axis.y.abs() < 1e-15, "{s:?}");
    // Without the tie the sample carries nothing (the discs do not touch).
    let alone = average_stress(&sim.stages.0, p, &Region::Whole { volume }).unwrap();
    assert_eq!(alone, dem::core::glam::DMat3::ZERO);

    #[cfg(feature = "vtk")]
    vtk_draws_the_tie(&sim);
}

/// The VTK force network holds one line, the tie's.
#[cfg(feature = "vtk")]
fn vtk_draws_the_tie(sim: &Simulation<D2, (ContactStage<D2, LinearLaw>, Tie)>) {
    let dir = std::env::temp_dir().join(format!("dem-interactions-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("network.vtk");
    dem::vtk::write_contacts(&path, &sim.world, &sim.stages).unwrap();
    let vtk = vtkio::Vtk::import(&path).expect("readable VTK");
    let vtkio::model::DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
        panic!("an unstructured grid");
    };
    let vtkio::model::Piece::Inline(piece) = &pieces[0] else {
        panic!("an inline piece");
    };
    assert_eq!(piece.cells.types.len(), 1, "one line, the tie's");
    std::fs::remove_dir_all(&dir).unwrap();
}
