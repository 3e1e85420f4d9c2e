//! Message types, service names, one QoS builder per service, and contract printing.
