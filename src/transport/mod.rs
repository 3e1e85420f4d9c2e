//! iceoryx2 node with prefix isolation, typed ports, wait modes, cleanup.
