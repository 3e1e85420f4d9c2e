//! iceoryx2 behind one small API: node creation with prefix isolation, typed ports opened with
//! the contract's QoS, the wait modes, termination handling and cleanup. Nothing else in
//! hubwatch imports iceoryx2 (except the derive in `contract`), so an upgrade touches two modules.

pub mod wait;

pub use wait::WaitMode;
