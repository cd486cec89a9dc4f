//! sl-measure: how good and how fast a render is — the metrics of one image
//! against another and the false-colour difference ([`compare`]),
//! path-traced references with their own noise ([`reference`]), the
//! regression renders of `configs/regress/` ([`regress`]), error against
//! run time ([`converge`]) and its log–log plots ([`plot`]).
//!
//! It renders through sl-render's library API and is the only crate that
//! draws plots (plotters). It must not depend on the binary (secondlight)
//! nor print: results are returned as values and words for the caller to
//! show. The metrics themselves (relMSE, RMSE, SSIM) live in
//! [`sl_render::metrics`], because a render with a reference reports its
//! error; they are re-exported here.

pub mod compare;
pub mod converge;
pub mod error;
pub mod plot;
pub mod reference;
pub mod regress;

pub use error::MeasureError;
pub use sl_render::metrics::{self, ImageError, image_error};
