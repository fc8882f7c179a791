//! Certificates of single allocations (filled in below).
