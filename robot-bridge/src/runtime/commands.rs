//! The command queue into a loop: lock-free, single producer, drained by the loop every tick.

use crate::robot::Command;

/// Capacity of the command queue into a loop thread.
pub const COMMAND_QUEUE_CAPACITY: usize = 256;

/// The producer end of a loop's command queue (lock-free, single producer).
pub type CommandProducer = rtrb::Producer<Command>;
/// The consumer end, drained by the loop every tick.
pub type CommandConsumer = rtrb::Consumer<Command>;

/// A new command queue of [`COMMAND_QUEUE_CAPACITY`].
pub fn command_queue() -> (CommandProducer, CommandConsumer) {
    rtrb::RingBuffer::new(COMMAND_QUEUE_CAPACITY)
}
