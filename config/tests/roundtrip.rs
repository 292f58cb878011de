//! Property: whatever valid configuration is printed (`check-config`'s TOML) loads back to
//! the same configuration, and environment overrides of numbers survive the string trip.

use std::collections::HashMap;

use motiond_config::{load_from_str, Config, HostFormat, HostSection, LogFormat, Timing};
use proptest::prelude::*;

fn arb_config() -> impl Strategy<Value = Config> {
    (
        (30u32..=2000, prop::bool::ANY, 0u32..=99, -1i32..8),
        (20u64..5000, 0.1f64..10.0, 20u64..5000),
        (0.0f64..0.1, 0.1f64..2.0, 0.5f64..0.7),
        prop::collection::vec((1024u16..65535, 0usize..5, prop::bool::ANY), 1..4),
        (prop::bool::ANY, "[a-zA-Z0-9_-]{0,16}"),
    )
        .prop_map(|(p, w, s, hosts, (json, token))| {
            let mut c = Config::default();
            c.pipeline.rate_hz = p.0;
            c.pipeline.timing = if p.1 { Timing::Spin } else { Timing::Sleep };
            c.pipeline.realtime_priority = p.2;
            c.pipeline.cpu = p.3;
            c.host_watchdog.timeout_ms = w.0;
            c.host_watchdog.fade_s = w.1;
            c.driver.feedback_timeout_ms = w.2;
            c.safety.length_margin_m = s.0;
            c.safety.velocity_limit_mps = s.1;
            c.geometry.z_neut_m = s.2;
            c.host = hosts
                .into_iter()
                .map(|(port, f, g)| HostSection {
                    bind: ([127, 0, 0, 1], port).into(),
                    format: [
                        HostFormat::Native,
                        HostFormat::Fgfs,
                        HostFormat::Xplane,
                        HostFormat::XplaneRref,
                        HostFormat::Auto,
                    ][f],
                    gravity_check: g,
                    ..HostSection::default()
                })
                .collect();
            c.log.format = if json {
                LogFormat::Json
            } else {
                LogFormat::Human
            };
            c.control.token = token;
            c
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn printed_toml_loads_back_identically(c in arb_config()) {
        let text = c.to_toml().unwrap();
        let back = load_from_str(&text, "printed", &HashMap::new()).unwrap();
        prop_assert_eq!(back, c);
    }

    #[test]
    fn numeric_environment_overrides_round_trip(
        rate in 30u32..=2000,
        fade in 0.01f64..100.0,
        cpu in -1i32..64,
        latency in prop::bool::ANY,
    ) {
        let env: HashMap<String, String> = [
            ("MOTIOND_PIPELINE__RATE_HZ", rate.to_string()),
            ("MOTIOND_HOST_WATCHDOG__FADE_S", fade.to_string()),
            ("MOTIOND_PIPELINE__CPU", cpu.to_string()),
            ("MOTIOND_PIPELINE__CPU_DMA_LATENCY", latency.to_string()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .collect();
        let c = load_from_str("", "empty", &env).unwrap();
        prop_assert_eq!(c.pipeline.rate_hz, rate);
        prop_assert_eq!(c.host_watchdog.fade_s, fade);
        prop_assert_eq!(c.pipeline.cpu, cpu);
        prop_assert_eq!(c.pipeline.cpu_dma_latency, latency);
    }
}
