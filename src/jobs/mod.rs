//! Long work run off the request path, over the store: the sweep pipeline ([`sweep`]) and
//! inverse-design jobs with their result cache ([`inverse`]).

pub mod inverse;
pub mod sweep;
