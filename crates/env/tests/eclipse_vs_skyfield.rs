//! Eclipse entry/exit times over 24 h of the mission orbit vs skyfield geometry
//! (validation/env/eclipse_skyfield.csv).
mod common;

use heliotrope_env::eclipse::{eclipse_events, EclipseEventKind};
use heliotrope_env::orbit::sso::sso_tle;
use heliotrope_env::orbit::tle::Tle;
use heliotrope_env::sun::sun_position_gcrf_m;
use heliotrope_env::time::{add_seconds, parse_epoch, EarthOrientation};

#[test]
fn eclipse_times_within_1_s_of_skyfield() {
    let t = common::read("eclipse_skyfield.csv");
    let (l1, l2) = sso_tle(525e3, 15.0, parse_epoch("2025-03-20T00:00:00").unwrap()).unwrap();
    let tle = Tle::from_lines(&l1, &l2).unwrap();
    let eop = EarthOrientation::default();
    let geometry = |s: f64| Ok((tle.state_gcrf_m(s / 60.0, &eop)?.0, sun_position_gcrf_m(add_seconds(tle.epoch(), s))));
    let events = eclipse_events(geometry, 86_400.0, 5.0).unwrap();
    assert_eq!(events.len(), t.rows.len());
    let mut worst: f64 = 0.0;
    let mut umbra_s = 0.0;
    let mut entered = None;
    for (i, e) in events.iter().enumerate() {
        let kind = match e.kind {
            EclipseEventKind::PenumbraEntry => "penumbra_entry",
            EclipseEventKind::UmbraEntry => "umbra_entry",
            EclipseEventKind::UmbraExit => "umbra_exit",
            EclipseEventKind::PenumbraExit => "penumbra_exit",
        };
        assert_eq!(kind, t.text(i, "kind"), "event {i}");
        worst = worst.max((e.t_s - t.get(i, "t_s")).abs());
        match e.kind {
            EclipseEventKind::UmbraEntry => entered = Some(e.t_s),
            EclipseEventKind::UmbraExit => umbra_s += e.t_s - entered.take().unwrap_or(0.0),
            _ => {}
        }
    }
    let umbra_s = umbra_s + entered.map_or(0.0, |s| 86_400.0 - s);
    println!("eclipse: {} events, worst time difference {worst:.3} s, umbra fraction {:.4}", events.len(), umbra_s / 86_400.0);
    assert!(worst <= 1.0, "{worst}");
}
