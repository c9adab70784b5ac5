//! Reading, validating and indexing a mesh, querying contacts and stepping a world whose wall
//! is the mesh allocate nothing.

use millstone_kernel::mesh::{HistoryCarry, MeshContact, MeshOptions, MeshWall, WallMesh};
use millstone_kernel::{Coefficients, HertzMindlin, Vec3, World, WorldConfig};
use crate::counting_alloc;
use counting_alloc::allocations;

const STL: &[u8] = include_bytes!("../../../launch_configs/jar_stadium_64.stl");

#[test]
fn read_index_and_query_allocate_nothing() {
    // Meshes are held by value: a thread with room for them (spawning allocates, before counting).
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(|| {
            let before = allocations();
            let opts = MeshOptions::new(0.005);
            let w = MeshWall::<524, 4096, 131072>::from_stl(STL, &opts).unwrap();
            let mut out = [MeshContact::NONE; 4];
            let mut total = 0usize;
            // A sweep through the jar: clear, near faces, sides, corners.
            for i in 0..20_000 {
                let f = i as f64 / 20_000.0;
                let p = Vec3::new(0.035 * (37.0 * f).sin(), 0.0199 * (53.0 * f).cos(), 0.0249 * (71.0 * f).sin());
                total += w.contacts(p, 0.005, &mut out);
            }
            let ok = w.check_ball(0.005).is_ok() && w.contains_ball(Vec3::ZERO, 0.005);
            let after = allocations();
            assert!(total > 1000 && ok, "the sweep must touch the walls ({total})");
            assert_eq!(after - before, 0, "the mesh code allocated {} times", after - before);
            // A world whose wall is the mesh: set, filled, driven, without allocating (the
            // world's box and the leaked mesh are made before counting).
            let cfg = WorldConfig::default();
            let mut world = Box::new(World::<32, 512, HertzMindlin>::new(cfg, cfg.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap());
            let wide = MeshOptions::new(0.006);
            let m: &'static dyn WallMesh = Box::leak(Box::new(MeshWall::<524, 4096, 131072>::from_stl(STL, &wide).unwrap()));
            let before = allocations();
            world.set_mesh(m, HistoryCarry::PerTriangle).unwrap();
            world.fill(24, 0.01, 3).unwrap();
            world.set_rpm(600.0).unwrap();
            world.run(20_000).unwrap();
            let after = allocations();
            assert!(world.collisions().ball_wall.count > 0, "the balls must hit the mesh");
            assert_eq!(after - before, 0, "the world with a mesh allocated {} times", after - before);
            // The counter works: this allocates.
            let v = vec![1u8; 10];
            assert!(allocations() > after && v.len() == 10);
        })
        .unwrap()
        .join()
        .unwrap();
}
