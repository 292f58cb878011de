//! The host-adapter seam. A host protocol is one [`HostAdapter`]: it decodes one datagram
//! into an aircraft state (SI, body axes; the protocol decoders are total and refuse
//! non-finite or impossible values) and may ask the listener to keep a subscription alive
//! (requests sent to the host at start and again whenever the stream stops, and a
//! cancellation sent when the listener stops, as X-Plane's `RREF` needs). [`adapter_for`] is
//! the single registration point: a new protocol is its decoder in `motiond_protocol`, one
//! arm here, and its config value.

use std::net::SocketAddr;
use std::time::Duration;

use motiond_config::HostSection;
use motiond_protocol::host::rref_incomplete;
use motiond_protocol::xplane_rref::{self, RrefDecoder};
use motiond_protocol::{
    decode_host_detect, DecodeError, HostFormat, HostOptions, HostSample, XplaneVersion,
};

/// One decoded datagram.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decoded {
    /// The format it was in (the recognised one under `auto`: detected once, here).
    pub format: HostFormat,
    pub sample: HostSample,
}

/// Requests the listener sends to the host, renews, and cancels.
#[derive(Debug, Clone)]
pub struct Subscription {
    /// Where the requests go (sent from the listener's own socket, so the answers come back
    /// to it).
    pub to: SocketAddr,
    /// The request datagrams, sent one after the other each time.
    pub requests: Vec<Vec<u8>>,
    /// Sent once when the listener stops (may be empty).
    pub cancel: Vec<Vec<u8>>,
    /// The renewal policy: whether to send the requests now, given the time since the last
    /// datagram the adapter decoded and since the requests were last sent (`None`: never).
    pub due: fn(since_answer: Option<Duration>, since_request: Option<Duration>) -> bool,
}

/// A host protocol.
pub trait HostAdapter: Send + Sync {
    /// Decode one datagram.
    fn decode(&mut self, bytes: &[u8]) -> Result<Decoded, DecodeError>;

    /// The subscription to keep alive, if the protocol needs one (none by default: the
    /// host streams on its own).
    fn subscription(&self) -> Option<Subscription> {
        None
    }
}

/// The formats the host sends unasked: motiond's native packet, FlightGear's `FGNetFDM`,
/// X-Plane's `DATA`, or any of them recognised per datagram.
#[derive(Debug, Clone, Copy)]
pub struct StreamAdapter {
    format: HostFormat,
    options: HostOptions,
}

impl HostAdapter for StreamAdapter {
    fn decode(&mut self, bytes: &[u8]) -> Result<Decoded, DecodeError> {
        decode_host_detect(self.format, &self.options, bytes)
            .map(|(format, sample)| Decoded { format, sample })
    }
}

/// X-Plane `RREF`: subscribes to the nine datarefs of [`xplane_rref::Dataref::ALL`] at
/// xplane_address and accumulates the answers (an answer may carry some of them); a sample
/// once every dataref has arrived (before that: `missing_record`).
#[derive(Debug, Clone)]
pub struct RrefAdapter {
    to: SocketAddr,
    decoder: RrefDecoder,
    options: HostOptions,
}

impl RrefAdapter {
    /// Subscribe at `to` (X-Plane's receive port).
    pub fn new(to: SocketAddr, options: HostOptions) -> RrefAdapter {
        RrefAdapter {
            to,
            decoder: RrefDecoder::new(),
            options,
        }
    }
}

impl HostAdapter for RrefAdapter {
    fn decode(&mut self, bytes: &[u8]) -> Result<Decoded, DecodeError> {
        let sample = self
            .decoder
            .decode(bytes, &self.options)?
            .ok_or_else(|| rref_incomplete(&self.decoder))?;
        Ok(Decoded {
            format: HostFormat::XplaneRref,
            sample,
        })
    }

    fn subscription(&self) -> Option<Subscription> {
        Some(Subscription {
            to: self.to,
            requests: xplane_rref::subscribe_all(xplane_rref::DEFAULT_FREQ_HZ)
                .iter()
                .map(|r| r.to_vec())
                .collect(),
            cancel: xplane_rref::unsubscribe_all()
                .iter()
                .map(|r| r.to_vec())
                .collect(),
            due: xplane_rref::subscription_due,
        })
    }
}

/// The adapter of one `[[host]]` table: the single place a host format is registered.
pub fn adapter_for(section: &HostSection) -> Box<dyn HostAdapter> {
    let options = HostOptions {
        xplane_version: XplaneVersion::from_number(section.xplane_version).unwrap_or_default(),
        // The gravity sign is judged on the stream by the listener (`host::stream`), not
        // per packet (a push-over to −1 g is no inverted stream; a steep bank hid one).
        gravity_check: false,
    };
    match section.format {
        format
        @ (HostFormat::Native | HostFormat::Fgfs | HostFormat::Xplane | HostFormat::Auto) => {
            Box::new(StreamAdapter { format, options })
        }
        HostFormat::XplaneRref => Box::new(RrefAdapter::new(section.xplane_address, options)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use motiond_protocol::native::{encode, HostPacket};

    #[test]
    fn auto_reports_the_recognised_format_and_refuses_garbage() {
        let section = HostSection {
            format: HostFormat::Auto,
            ..HostSection::default()
        };
        let mut a = adapter_for(&section);
        let state = motiond_core::AircraftState::level();
        let bytes = encode(&HostPacket::from_state(7, 1.5, &state, false));
        let d = a.decode(&bytes).unwrap();
        assert_eq!(d.format, HostFormat::Native);
        assert_eq!(d.sample.sequence, Some(7));
        assert!(a.decode(&[0u8; 13]).is_err());
        assert!(a.subscription().is_none());
    }

    #[test]
    fn rref_subscribes_at_xplane_address_and_accumulates_answers() {
        use motiond_protocol::xplane_rref::{
            decode_request, write_answer, Dataref, RrefFrame, COUNT, REQUEST_LEN,
        };
        let section = HostSection {
            format: HostFormat::XplaneRref,
            xplane_address: "127.0.0.1:49010".parse().unwrap(),
            ..HostSection::default()
        };
        let mut a = adapter_for(&section);
        let s = a.subscription().expect("RREF keeps a subscription");
        assert_eq!(s.to.port(), 49010);
        assert_eq!((s.requests.len(), s.cancel.len()), (COUNT, COUNT));
        for (k, (r, c)) in s.requests.iter().zip(&s.cancel).enumerate() {
            assert_eq!(r.len(), REQUEST_LEN);
            let (r, c) = (decode_request(r).unwrap(), decode_request(c).unwrap());
            assert_eq!((r.index, r.freq_hz), (k as i32, 100));
            assert_eq!((c.index, c.freq_hz), (k as i32, 0));
            assert_eq!(r.dataref(), Dataref::from_index(k as i32));
        }
        assert!((s.due)(None, None));
        assert!(!(s.due)(Some(Duration::from_millis(10)), None));
        // The forces in one answer, the rest in another: a sample only after both.
        let mut fr = RrefFrame::LEVEL;
        fr.set(Dataref::GAxil, -0.5);
        let mut buf = [0u8; 128];
        let pairs: Vec<(i32, f32)> = Dataref::ALL
            .iter()
            .map(|d| (d.index(), fr.get(*d) as f32))
            .collect();
        let n = write_answer(&mut buf, &pairs[..3]).unwrap();
        let e = a.decode(&buf[..n]).unwrap_err();
        assert_eq!(e.kind(), "missing_record");
        let n = write_answer(&mut buf, &pairs[3..]).unwrap();
        let d = a.decode(&buf[..n]).unwrap();
        assert_eq!(d.format, HostFormat::XplaneRref);
        // g_axil is aft: −0.5 g there is +0.5 g forward.
        let f = d.sample.state.specific_force_mps2;
        assert!((f.x - 0.5 * motiond_core::G).abs() < 1e-5, "{f:?}");
        assert!((f.z + motiond_core::G).abs() < 1e-5, "{f:?}");
    }
}
