//! Scenario A: two unicycles carrying a bar through a compliant contact. Its [`scenario`] loader,
//! the kinematic [`plant`] with the contact, the lockstep runner [`sim`], and the thesis's
//! [`claims`] judged on a run.

pub mod claims;
pub mod plant;
pub mod scenario;
pub mod sim;
