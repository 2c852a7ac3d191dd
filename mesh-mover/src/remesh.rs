//! [`KernelRemesher`]: the kernel's constrained-Delaunay mesher
//! ([`fem_kernel::meshgen::channel::mesh_fluid_around_interface`]) behind the
//! [`FluidRemesher`] trait. The interface loop's vertices become constrained mesh
//! vertices and its edge nodes the edge nodes of those boundary edges, both kept
//! bit-exactly, so the fluid stays conforming with the (never remeshed) solid mesh;
//! the walls and openings are rediscretised at the sizing, graded with the distance
//! to the interface.

use fem_kernel::mesh::TriMesh;
use fem_kernel::meshgen::channel::{mesh_fluid_around_interface, ChannelSpec, MeshSizing};

use crate::motion::FluidRemesher;
use crate::window::ChannelWindow;

/// Remesh with the kernel mesher at a fixed sizing (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KernelRemesher {
    /// Element sizes of the regenerated mesh (use the initial mesh's sizing).
    pub sizing: MeshSizing,
}

impl KernelRemesher {
    /// A remesher with the given sizing.
    pub fn new(sizing: MeshSizing) -> Self {
        KernelRemesher { sizing }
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
        mesh_fluid_around_interface(&channel, interface_loop, &self.sizing)
            .map_err(|e| e.to_string())
    }
}
