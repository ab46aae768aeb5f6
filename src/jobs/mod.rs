//! Long work run off the request path, over the store: sweeps ([`sweep`]) and their atlases
//! ([`atlas`]) on one chunk pipeline, inverse-design jobs with their result cache
//! ([`inverse`]), and the service's persistent job queue with its bounded pool of workers
//! ([`queue`]).

pub mod atlas;
pub mod inverse;
mod pipeline;
pub mod queue;
pub mod sweep;
pub mod track;
