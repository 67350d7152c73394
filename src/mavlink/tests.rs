//! The node as a client sees it, without sockets.
