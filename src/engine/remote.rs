//! A backend whose batches fly elsewhere: [`RemoteBackend`] hands each
//! batch, as plain bytes, to a function (the Python package's Ray driver)
//! that splits it by particle over workers and returns every flight's
//! outcome in pair order; each worker flies its share with
//! [`fly_encoded`] on its own backend. Pair order is particle-major, so the
//! shares concatenated in order are the whole batch's outcomes, and a
//! flight's bits do not depend on the batch it flew in: any split gives the
//! bits one local backend gives.

use crate::backend::{Backend, Batch, FlightResult};
use crate::error::bad;
use crate::kernel::controller::ParticleController;
use crate::kernel::flight::FlightState;
use crate::kernel::params::{FlightParams, Gains};
use anyhow::Result;

/// One batch as bytes: the scenarios' flight constants, the particles'
/// gains and (empty, or one per particle) controllers, each the kernel's
/// own `#[repr(C)]` layout; `full`: whole flight states wanted, not only
/// the 16-byte outcomes.
pub struct EncodedBatch<'a> {
    pub scenarios: &'a [u8],
    pub gains: &'a [u8],
    pub controllers: &'a [u8],
    pub full: bool,
}

/// Sends an encoded batch away and returns the outcomes' bytes
/// ([`FlightResult`]s, or [`FlightState`]s when `full`), in pair order.
pub type FanOut = dyn FnMut(&EncodedBatch) -> Result<Vec<u8>> + Send;

pub struct RemoteBackend {
    name: String,
    fan_out: Box<FanOut>,
}

impl RemoteBackend {
    pub fn new(name: String, fan_out: Box<FanOut>) -> RemoteBackend {
        RemoteBackend { name, fan_out }
    }

    fn send<T: bytemuck::Pod>(&mut self, batch: &Batch, full: bool) -> Result<Vec<T>> {
        batch.check()?;
        let bytes = (self.fan_out)(&EncodedBatch {
            scenarios: bytemuck::cast_slice(batch.scenarios),
            gains: bytemuck::cast_slice(batch.gains),
            controllers: bytemuck::cast_slice(batch.controllers),
            full,
        })?;
        let size = std::mem::size_of::<T>();
        if bytes.len() != batch.pairs() * size {
            return Err(anyhow::anyhow!(
                "the workers returned {} bytes for {} flights of {size}",
                bytes.len(),
                batch.pairs()
            ));
        }
        Ok(bytes
            .chunks_exact(size)
            .map(bytemuck::pod_read_unaligned)
            .collect())
    }
}

impl Backend for RemoteBackend {
    fn describe(&self) -> String {
        self.name.clone()
    }

    fn run(&mut self, batch: &Batch) -> Result<Vec<FlightState>> {
        self.send(batch, true)
    }

    fn run_results(&mut self, batch: &Batch) -> Result<Vec<FlightResult>> {
        self.send(batch, false)
    }
}

fn decode<T: bytemuck::Pod>(what: &str, bytes: &[u8]) -> Result<Vec<T>> {
    let size = std::mem::size_of::<T>();
    if bytes.len() % size != 0 {
        return Err(bad(format!(
            "{what}: {} bytes is not a whole number of {size}-byte records",
            bytes.len()
        )));
    }
    Ok(bytes
        .chunks_exact(size)
        .map(bytemuck::pod_read_unaligned)
        .collect())
}

/// A worker's share: flies the encoded batch on `backend` and returns its
/// outcomes' bytes in pair order.
pub fn fly_encoded(backend: &mut dyn Backend, batch: &EncodedBatch) -> Result<Vec<u8>> {
    let scenarios: Vec<FlightParams> = decode("scenarios", batch.scenarios)?;
    let gains: Vec<Gains> = decode("gains", batch.gains)?;
    let controllers: Vec<ParticleController> = decode("controllers", batch.controllers)?;
    let b = Batch::new(&scenarios, &gains).with_controllers(&controllers);
    b.check()?;
    if b.pairs() == 0 {
        return Ok(Vec::new());
    }
    Ok(if batch.full {
        bytemuck::cast_slice(&backend.run(&b)?).to_vec()
    } else {
        bytemuck::cast_slice(&backend.run_results(&b)?).to_vec()
    })
}

/// The bytes of one particle's gains and controller, so a driver can split
/// a batch by particle without knowing the layouts.
pub fn record_sizes() -> (usize, usize) {
    (
        std::mem::size_of::<Gains>(),
        std::mem::size_of::<ParticleController>(),
    )
}
