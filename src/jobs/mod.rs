//! Long work run off the request path: the sweep pipeline ([`sweep`]) and, for the service,
//! the workers that run queued jobs.

pub mod sweep;
