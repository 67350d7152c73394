//! The node's outbox: everything a vehicle sends, queued by the services in the order they
//! send it, with where it goes and whether it may be dropped. [`super::Node::write_frames`]
//! frames it.

use super::LinkId;
use super::dialect::{MavMessage, MavResult};
use super::telemetry;
use crate::vehicle::Severity;

/// Where an outgoing message goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dest {
    /// Every link.
    All,
    /// One link.
    Link(LinkId),
}

/// An outgoing message with where it goes and whether it may be dropped under load.
#[derive(Clone, Debug)]
pub struct Queued {
    /// Destination.
    pub dest: Dest,
    /// What to send.
    pub item: Outgoing,
    /// A reply or event that must not be dropped (telemetry may be).
    pub reliable: bool,
}

/// An outgoing message.
// Nearly everything sent is a `Msg`; boxing it would cost an allocation per message.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum Outgoing {
    /// A message of the dialect.
    Msg(MavMessage),
    /// An ACK for a command id the dialect does not know.
    RawAck {
        /// Command id.
        command: u16,
        /// Result.
        result: MavResult,
        /// Requester.
        target_system: u8,
        /// Requester.
        target_component: u8,
    },
}

/// The messages queued for sending, in order.
#[derive(Clone, Debug, Default)]
pub struct Outbox {
    queued: Vec<Queued>,
    /// The id of the last STATUSTEXT sent (chunks of one text share it).
    statustext_id: u16,
}

impl Outbox {
    /// Queues a reply or event (never dropped).
    pub fn reply(&mut self, dest: Dest, msg: MavMessage) {
        self.queued.push(Queued {
            dest,
            item: Outgoing::Msg(msg),
            reliable: true,
        });
    }

    /// Queues a telemetry message (may be dropped when a link is congested).
    pub fn stream(&mut self, dest: Dest, msg: MavMessage) {
        self.queued.push(Queued {
            dest,
            item: Outgoing::Msg(msg),
            reliable: false,
        });
    }

    /// Queues an ACK for a command id the dialect does not know, to the requester.
    pub fn raw_ack(&mut self, link: LinkId, command: u16, result: MavResult, to: (u8, u8)) {
        self.queued.push(Queued {
            dest: Dest::Link(link),
            item: Outgoing::RawAck {
                command,
                result,
                target_system: to.0,
                target_component: to.1,
            },
            reliable: true,
        });
    }

    /// Queues a STATUSTEXT (chunked when long) for every link.
    pub fn say(&mut self, severity: Severity, text: &str) {
        self.statustext_id = self.statustext_id.wrapping_add(1).max(1);
        for m in telemetry::statustext(severity, text, self.statustext_id) {
            self.reply(Dest::All, m);
        }
    }

    /// Takes everything queued.
    pub fn drain(&mut self) -> std::vec::Drain<'_, Queued> {
        self.queued.drain(..)
    }

    /// Takes the queue out to be walked (hand it back with [`Outbox::restore`], so that its
    /// allocation serves the next step).
    pub(super) fn take(&mut self) -> Vec<Queued> {
        std::mem::take(&mut self.queued)
    }

    /// Gives back a queue taken with [`Outbox::take`], emptied.
    pub(super) fn restore(&mut self, mut queue: Vec<Queued>) {
        queue.clear();
        if self.queued.is_empty() {
            self.queued = queue;
        }
    }
}
