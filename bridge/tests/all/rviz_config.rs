//! launch_configs/mill.rviz must show what the default bridge publishes: its fixed frame is
//! the bridge's world frame, and its displays read topics the default node has.

use std::path::Path;

use millstone_bridge::config::BridgeConfig;
use yaml_rust2::{Yaml, YamlLoader};

fn topics(y: &Yaml, out: &mut Vec<String>) {
    match y {
        Yaml::Hash(h) => {
            for (k, v) in h {
                if k.as_str() == Some("Topic")
                    && let Some(t) = v["Value"].as_str()
                {
                    out.push(t.to_string());
                }
                topics(v, out);
            }
        }
        Yaml::Array(a) => a.iter().for_each(|v| topics(v, out)),
        _ => {}
    }
}

#[test]
fn rviz_config_matches_the_default_bridge() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let text = std::fs::read_to_string(repo.join("launch_configs/mill.rviz")).unwrap();
    let doc = &YamlLoader::load_from_str(&text).unwrap()[0];
    let (cfg, _) = BridgeConfig::load(&repo.join("launch_configs/bridge.toml")).unwrap();
    let vm = &doc["Visualization Manager"];
    assert_eq!(vm["Global Options"]["Fixed Frame"].as_str(), Some(cfg.ros.frames.world.as_str()));
    let mut t = Vec::new();
    topics(doc, &mut t);
    let ns = &cfg.ros.namespace;
    assert_eq!(t, vec![format!("{ns}/balls"), format!("{ns}/jar_pose")]);
    let classes: Vec<&str> = vm["Displays"].as_vec().unwrap().iter().filter_map(|d| d["Class"].as_str()).collect();
    assert!(classes.contains(&"rviz_default_plugins/TF"), "{classes:?}");
}
