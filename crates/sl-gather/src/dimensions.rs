//! Which sampler dimensions each decision of a camera sample reads (pbrt's
//! dimension counter, padded): fixed per path vertex and per use, so a
//! path's depth-d light sample or BSDF sample always reads the same
//! Sobol dimensions whatever happened before it, and no two decisions of
//! one sample read the same one. On an independent stream none of this
//! changes a number.
//!
//! Layout of a camera sample (dimension: use):
//! - 0–1: the film position (`FILM_DIMENSIONS`, drawn by the film);
//! - from 2, 7 per camera-path vertex for the first [`CAMERA_VERTICES`]
//!   (counting a thin wall's pass-through as a vertex): the light sample
//!   (light choice, point on it), then the BSDF sample (direction, lobe)
//!   and Russian roulette;
//! - then, at each gather ray's sub-sample (`s·N + j`), its direction and
//!   7 per vertex of its specular walk, for the first [`GATHER_VERTICES`];
//! - then, at each explicit ray's sub-sample, the voxel choice and the
//!   target in it (a photon, or a point of the cube: three).
//!
//! Deeper vertices read the hashed PCG fallback: their contribution is
//! small and low discrepancy buys little there.

use sl_geometry::sampling::{Dimensions, FILM_DIMENSIONS, RandomStream};

/// Dimensions of a light sample: the light's choice and a 2-D point on it.
const LIGHT: u32 = 3;
/// Dimensions of a scattering decision: the BSDF's 2-D direction, its
/// lobe, and Russian roulette.
const SCATTER: u32 = 4;

/// Camera-path vertices whose decisions read Sobol dimensions.
pub(crate) const CAMERA_VERTICES: u32 = 8;
/// Gather-ray walk vertices whose decisions read Sobol dimensions.
pub(crate) const GATHER_VERTICES: u32 = 2;

/// The dimensions of a path's vertices from `start`, `LIGHT + SCATTER` each.
#[derive(Clone, Copy, Debug)]
pub(crate) struct VertexDimensions {
    start: u32,
    vertices: u32,
}

impl VertexDimensions {
    /// One past the last dimension.
    const fn end(self) -> u32 {
        self.start + self.vertices * (LIGHT + SCATTER)
    }

    fn at(self, vertex: u32, offset: u32, len: u32) -> Dimensions {
        if vertex < self.vertices {
            Dimensions {
                start: self.start + vertex * (LIGHT + SCATTER) + offset,
                len,
            }
        } else {
            Dimensions::NONE
        }
    }

    /// The same layout from `vertex` on: a walk that starts there (its
    /// vertex 0 is this one's `vertex`).
    pub(crate) const fn starting_at(self, vertex: u32) -> Self {
        let skipped = if vertex < self.vertices { vertex } else { self.vertices };
        VertexDimensions {
            start: self.start + skipped * (LIGHT + SCATTER),
            vertices: self.vertices - skipped,
        }
    }

    /// Before the light sample at `vertex`.
    pub(crate) fn light(self, rng: &mut RandomStream, vertex: u32) {
        rng.use_dimensions(self.at(vertex, 0, LIGHT));
    }

    /// Before the BSDF sample and roulette at `vertex`.
    pub(crate) fn scatter(self, rng: &mut RandomStream, vertex: u32) {
        rng.use_dimensions(self.at(vertex, LIGHT, SCATTER));
    }
}

/// A camera path's vertices.
pub(crate) const CAMERA_PATH: VertexDimensions = VertexDimensions {
    start: FILM_DIMENSIONS.end(),
    vertices: CAMERA_VERTICES,
};

/// A gather ray's direction.
const GATHER_DIRECTION: Dimensions = Dimensions {
    start: CAMERA_PATH.end(),
    len: 2,
};

/// The vertices of a gather ray's specular walk.
pub(crate) const GATHER_WALK: VertexDimensions = VertexDimensions {
    start: GATHER_DIRECTION.end(),
    vertices: GATHER_VERTICES,
};

/// An explicit ray's voxel choice and target.
const EXPLICIT: Dimensions = Dimensions {
    start: GATHER_WALK.end(),
    len: 4,
};

/// Before gather ray `j` of `n`: its sub-sample, at its direction.
pub(crate) fn gather_ray(rng: &mut RandomStream, j: u32, n: u32) {
    rng.use_sub_sample(j, n);
    rng.use_dimensions(GATHER_DIRECTION);
}

/// Before explicit ray `j` of `n`: its sub-sample, at its voxel choice.
pub(crate) fn explicit_ray(rng: &mut RandomStream, j: u32, n: u32) {
    rng.use_sub_sample(j, n);
    rng.use_dimensions(EXPLICIT);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uses_do_not_overlap() {
        // Every use of a camera sample, in layout order: each starts where
        // the one before ends, so none reads another's dimensions.
        let mut uses = vec![FILM_DIMENSIONS];
        let vertices =
            |p: VertexDimensions| (0..p.vertices).flat_map(move |v| [p.at(v, 0, LIGHT), p.at(v, LIGHT, SCATTER)]);
        uses.extend(vertices(CAMERA_PATH));
        uses.push(GATHER_DIRECTION);
        uses.extend(vertices(GATHER_WALK));
        uses.push(EXPLICIT);
        assert!(uses.windows(2).all(|w| w[0].end() == w[1].start), "{uses:?}");
        assert_eq!(CAMERA_PATH.at(CAMERA_VERTICES, LIGHT, SCATTER), Dimensions::NONE);
        assert_eq!(GATHER_WALK.at(GATHER_VERTICES, 0, LIGHT), Dimensions::NONE);
    }
}
