//! The shipped Foxglove layout only plots fields the recorder actually writes.

use bus_schema::doc::all_payloads;

#[test]
fn every_plot_path_names_a_recorded_topic_and_field() {
    let text = include_str!("../../configs/foxglove/ghv_flight.json");
    let v: serde_json::Value = serde_json::from_str(text).unwrap();
    let cfg = v["configById"].as_object().unwrap();
    let mut checked = 0;
    for (id, panel) in cfg {
        if !id.starts_with("Plot!") {
            continue;
        }
        for p in panel["paths"].as_array().unwrap() {
            let path = p["value"].as_str().unwrap();
            let (topic, field) = path.trim_start_matches('/').split_once('.').unwrap();
            let payload = all_payloads()
                .into_iter()
                .find(|pl| pl.service.topic == topic)
                .unwrap_or_else(|| panic!("{id}: no recorded topic /{topic}"));
            assert!(
                payload.fields.iter().any(|f| f.name == field),
                "{id}: /{topic} has no field {field}"
            );
            checked += 1;
        }
    }
    assert!(checked >= 20, "only {checked} plot paths");
    for panel in ["3D!vehicle", "map!track", "RosOut!log"] {
        assert!(cfg.contains_key(panel), "layout lacks {panel}");
    }
}
