//! [`KernelRemesher`]: the kernel's constrained-Delaunay mesher
//! ([`fem_kernel::meshgen::channel::mesh_fluid_around_interface`]) behind the
//! [`FluidRemesher`] trait. The interface loop's vertices become constrained mesh
//! vertices and its edge nodes the edge nodes of those boundary edges, both kept
//! bit-exactly, so the fluid stays conforming with the (never remeshed) solid mesh;
//! the walls and openings are rediscretised at the sizing, graded with the distance
//! to the interface.
//!
//! For a mirror-symmetric scene ([`KernelRemesher::mirror_symmetric`]) the fluid's
//! upper half is meshed and reflected
//! ([`fem_kernel::meshgen::channel::mesh_fluid_around_interface_symmetric`]), so a
//! remesh does not seed the DEP instability of the θ0 = 90° cases (docs/architecture.md, "Coupling a free particle")
//! with an asymmetric mesh. The interface nodes are then put back at the given
//! positions (they differ from the mirrored ones by at most the symmetry
//! tolerance, 1e-3 of the interface element size), keeping the conforming
//! interface bit-exact. When the particle is no longer symmetric within that
//! tolerance, the plain mesher is used and a warning says so.

use fem_kernel::mesh::TriMesh;
use fem_kernel::meshgen::channel::{
    mesh_fluid_around_interface, mesh_fluid_around_interface_symmetric, ChannelSpec, MeshSizing,
};

use crate::motion::FluidRemesher;
use crate::window::ChannelWindow;

/// Remesh with the kernel mesher at a fixed sizing (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KernelRemesher {
    /// Element sizes of the regenerated mesh (use the initial mesh's sizing).
    pub sizing: MeshSizing,
    /// Mesh the upper half and reflect it while the particle is mirror-symmetric.
    pub symmetric: bool,
}

/// Symmetry tolerance of a mirrored remesh, relative to the interface element size.
const SYMMETRY_TOLERANCE: f64 = 1e-3;

impl KernelRemesher {
    /// A remesher with the given sizing.
    pub fn new(sizing: MeshSizing) -> Self {
        KernelRemesher {
            sizing,
            symmetric: false,
        }
    }

    /// A remesher that keeps the fluid mesh mirror-symmetric about the channel's
    /// centre line while the particle is (see the module docs).
    pub fn mirror_symmetric(sizing: MeshSizing) -> Self {
        KernelRemesher {
            sizing,
            symmetric: true,
        }
    }
}

impl FluidRemesher for KernelRemesher {
    fn remesh(
        &mut self,
        window: &ChannelWindow,
        interface_loop: &[[f64; 2]],
    ) -> Result<(TriMesh, Vec<usize>), String> {
        let channel = ChannelSpec {
            x_min: window.x_min,
            x_max: window.x_max,
            y_min: window.y_min,
            y_max: window.y_max,
        };
        if self.symmetric {
            let tol = SYMMETRY_TOLERANCE * self.sizing.h_interface;
            match mesh_fluid_around_interface_symmetric(&channel, interface_loop, &self.sizing, tol)
            {
                Ok((mut mesh, ids)) => {
                    for (&n, p) in ids.iter().zip(interface_loop) {
                        mesh.nodes[n] = *p;
                    }
                    return Ok((mesh, ids));
                }
                Err(e) => tracing::warn!(
                    "mirror-symmetric remesh not possible ({e}); remeshing without symmetry"
                ),
            }
        }
        mesh_fluid_around_interface(&channel, interface_loop, &self.sizing)
            .map_err(|e| e.to_string())
    }
}
