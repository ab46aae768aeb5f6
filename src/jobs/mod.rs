//! Long work run off the request path, over the store: the sweep pipeline ([`sweep`]) and
//! inverse-design jobs with their result cache ([`inverse`]), and the service's persistent job
//! queue with its bounded pool of workers ([`queue`]).

pub mod atlas;
pub mod inverse;
pub mod queue;
pub mod sweep;
