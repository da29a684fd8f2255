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

/// The layout's 3D panels follow the recorder's body frame and name only frames the recorder
/// writes, and its "Vehicle model" indicator (which makes Foxglove's first read carry the
/// model, README "Visible at the first frame") matches the model's first entity.
#[test]
fn the_3d_panels_and_the_model_indicator_match_what_the_recorder_writes() {
    use recorder::foxglove;
    let v: serde_json::Value =
        serde_json::from_str(include_str!("../../configs/foxglove/ghv_flight.json")).unwrap();
    let cfg = v["configById"].as_object().unwrap();
    let s = bus_schema::PlantState::default();
    let tf = foxglove::frame_transforms(&s, 0);
    let frames: Vec<&str> = tf["transforms"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|t| {
            [
                t["parent_frame_id"].as_str().unwrap(),
                t["child_frame_id"].as_str().unwrap(),
            ]
        })
        .collect();
    let panels: Vec<_> = cfg.iter().filter(|(id, _)| id.starts_with("3D!")).collect();
    assert_eq!(panels.len(), 2);
    for (id, p) in panels {
        assert_eq!(p["followTf"], foxglove::FRAME_BASE_LINK, "{id}");
        assert_eq!(p["followMode"], "follow-pose", "{id}");
        for key in p["transforms"].as_object().unwrap().keys() {
            let f = key.strip_prefix("frame:").unwrap();
            assert!(frames.contains(&f), "{id}: frame {f} is not written");
        }
        assert_eq!(p["topics"]["/vehicle_model"]["visible"], true, "{id}");
    }
    let ind = &cfg["Indicator!model"];
    assert_eq!(ind["path"], "/vehicle_model.entities[0].id");
    let first = foxglove::vehicle_scene(0)["entities"][0]["id"].clone();
    assert_eq!(ind["rules"][0]["rawValue"], first);
    assert_eq!(cfg["RosOut!log"]["topicToRender"], "/log");
}
