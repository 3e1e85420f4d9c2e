//! Campaigns (filled in below).
