//! sl-photon: pass 1 of photon mapping — photons emitted from the lights,
//! traced through the scene, stored at diffuse hits in the global and
//! caustic photon maps; k-nearest-neighbour search, density estimation and
//! precomputed irradiance (Christensen 1999).
//!
//! Depends on sl-geometry and sl-scene only; it must not know about the
//! split, gathering, images or configs. (Built in issue #3; this crate
//! holds only its contract for now.)
