//! Mesh topology: unique edges with their elements, element neighbours across
//! each local edge, and node → elements incidence (CSR).
//!
//! Built once per mesh topology (it does not depend on coordinates, so a moved
//! mesh keeps it). Edge `k` of an element is its local edge
//! [`EDGE_CORNERS`]`[k]` with edge node `3 + k`.

use std::collections::HashMap;

use crate::mesh::{TriMesh, EDGE_CORNERS};

/// One unique mesh edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MeshEdge {
    /// The two corner vertices, smaller id first.
    pub vertices: [usize; 2],
    /// The P2 edge node.
    pub edge_node: usize,
    /// First element and its local edge index.
    pub first: (usize, usize),
    /// Second element and its local edge index; `None` on the boundary.
    pub second: Option<(usize, usize)>,
}

impl MeshEdge {
    /// True when only one element has this edge.
    pub fn is_boundary(&self) -> bool {
        self.second.is_none()
    }
}

/// Edge table, neighbours and node incidence of a [`TriMesh`].
#[derive(Clone, Debug, Default)]
pub struct Topology {
    /// Unique edges, in order of first appearance over the elements.
    pub edges: Vec<MeshEdge>,
    /// Edge id of each element's local edge `k`.
    pub element_edges: Vec<[usize; 3]>,
    /// Neighbour element across each local edge (`None` on the boundary).
    pub neighbours: Vec<[Option<usize>; 3]>,
    node_offsets: Vec<usize>,
    node_elements: Vec<usize>,
}

impl Topology {
    /// Build the topology; fails (with a message naming the elements) on a
    /// non-manifold edge (3+ elements) or a non-conforming edge (the two
    /// elements disagree on its edge node).
    pub fn new(mesh: &TriMesh) -> Result<Self, String> {
        let ne = mesh.n_elements();
        let mut index: HashMap<(usize, usize), usize> = HashMap::with_capacity(2 * ne);
        let mut edges: Vec<MeshEdge> = Vec::with_capacity(2 * ne);
        let mut element_edges = vec![[0; 3]; ne];
        let mut neighbours = vec![[None; 3]; ne];
        for (e, el) in mesh.elements.iter().enumerate() {
            for (k, &(i0, i1)) in EDGE_CORNERS.iter().enumerate() {
                let (a, b) = (el[i0], el[i1]);
                let key = (a.min(b), a.max(b));
                match index.get(&key) {
                    None => {
                        index.insert(key, edges.len());
                        element_edges[e][k] = edges.len();
                        edges.push(MeshEdge {
                            vertices: [key.0, key.1],
                            edge_node: el[3 + k],
                            first: (e, k),
                            second: None,
                        });
                    }
                    Some(&id) => {
                        let edge = &mut edges[id];
                        if let Some((second, _)) = edge.second {
                            return Err(format!(
                                "edge {key:?} is shared by three or more elements ({}, {second}, \
                                 {e}): the mesh is not a manifold",
                                edge.first.0
                            ));
                        }
                        if edge.edge_node != el[3 + k] {
                            return Err(format!(
                                "edge {key:?}: elements {} and {e} use different edge nodes \
                                 ({} vs {}): the P2 mesh is not conforming",
                                edge.first.0,
                                edge.edge_node,
                                el[3 + k]
                            ));
                        }
                        edge.second = Some((e, k));
                        element_edges[e][k] = id;
                        let (f, fk) = edge.first;
                        neighbours[e][k] = Some(f);
                        neighbours[f][fk] = Some(e);
                    }
                }
            }
        }
        // node → elements (every node, vertices and edge nodes)
        let n = mesh.n_nodes();
        let mut count = vec![0usize; n + 1];
        for el in &mesh.elements {
            for &k in el {
                count[k + 1] += 1;
            }
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut node_elements = vec![0; count[n]];
        for (e, el) in mesh.elements.iter().enumerate() {
            for &k in el {
                node_elements[fill[k]] = e;
                fill[k] += 1;
            }
        }
        Ok(Topology {
            edges,
            element_edges,
            neighbours,
            node_offsets: count,
            node_elements,
        })
    }

    /// Elements that contain node `node` (vertex or edge node), ascending.
    pub fn elements_of_node(&self, node: usize) -> &[usize] {
        &self.node_elements[self.node_offsets[node]..self.node_offsets[node + 1]]
    }

    /// Number of unique edges.
    pub fn n_edges(&self) -> usize {
        self.edges.len()
    }

    /// Edges with a single element.
    pub fn boundary_edges(&self) -> impl Iterator<Item = &MeshEdge> + '_ {
        self.edges.iter().filter(|e| e.is_boundary())
    }

    /// Vertices adjacent to vertex `v` through an edge (built on demand; O(incident elements)).
    pub fn vertex_neighbours(&self, mesh: &TriMesh, v: usize) -> Vec<usize> {
        let mut out: Vec<usize> = self
            .elements_of_node(v)
            .iter()
            .flat_map(|&e| mesh.elements[e][..3].iter().copied())
            .filter(|&w| w != v)
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Check that `mesh.boundary` lists exactly the topological boundary edges
    /// (each once, with matching element and local edge).
    pub fn check_boundary(&self, mesh: &TriMesh) -> Result<(), String> {
        let n_topo = self.boundary_edges().count();
        if n_topo != mesh.boundary.len() {
            return Err(format!(
                "mesh lists {} boundary edges but {n_topo} edges have a single element",
                mesh.boundary.len()
            ));
        }
        for (i, b) in mesh.boundary.iter().enumerate() {
            let id = self.element_edges[b.element][b.local_edge];
            if !self.edges[id].is_boundary() {
                return Err(format!("boundary edge {i} is interior (two elements)"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meshgen::channel::{mesh_channel_with_particle, ChannelSpec, MeshSizing};

    #[test]
    fn euler_characteristic_and_boundary_of_a_channel() {
        let ch = ChannelSpec::centred(4.0, 1.0);
        let s = MeshSizing {
            h_interface: 0.2,
            h_far: 0.2,
            growth: 0.2,
        };
        let m = mesh_channel_with_particle(&ch, None, &s, false)
            .unwrap()
            .fluid;
        let t = Topology::new(&m).unwrap();
        // V − E + F = 1 for a disc; P2 mesh: one edge node per edge.
        let (v, e, f) = (
            m.n_vertices as i64,
            t.n_edges() as i64,
            m.n_elements() as i64,
        );
        assert_eq!(v - e + f, 1);
        assert_eq!(m.n_nodes() as i64, v + e);
        t.check_boundary(&m).unwrap();
        // Neighbour relation is symmetric.
        for (a, nb) in t.neighbours.iter().enumerate() {
            for b in nb.iter().flatten() {
                assert!(t.neighbours[*b].contains(&Some(a)));
            }
        }
        // Incidence: every element appears under each of its six nodes.
        for (e, el) in m.elements.iter().enumerate() {
            for &k in el {
                assert!(t.elements_of_node(k).contains(&e));
            }
        }
        // An edge node belongs to one or two elements.
        for k in m.n_vertices..m.n_nodes() {
            let c = t.elements_of_node(k).len();
            assert!(c == 1 || c == 2);
        }
    }

    #[test]
    fn nonconforming_edge_is_reported() {
        let nodes = vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [0.0, 1.0],
            [1.0, 1.0],
            [0.5, 0.0],
            [0.5, 0.5],
            [0.0, 0.5],
            [1.0, 0.5],
            [0.5, 1.0],
            [0.5, 0.5],
        ];
        let m = TriMesh {
            nodes,
            n_vertices: 4,
            elements: vec![[0, 1, 2, 4, 5, 6], [1, 3, 2, 7, 8, 9]],
            boundary: vec![],
            parts: vec![],
        };
        let err = Topology::new(&m).unwrap_err();
        assert!(err.contains("not conforming"), "{err}");
    }
}
