//! sl-split: the paper's contribution — a voxel grid over the scene that
//! splits the global photon map, in photon-index order, into a low-energy
//! map and a high-energy map standing for the strong secondary lights
//! (paper §3, eq. 1–2), and the sampling of high-energy voxels.
//!
//! Depends on sl-photon and below; it must not know about gathering,
//! images or configs. (Built in issue #4; this crate holds only its
//! contract for now.)
