//! The ROS 2 command line (`--ros-args … [--]`) and environment (`ROS_DOMAIN_ID`), as `rcl`
//! reads them: `-r __ns:=/ns`, `-r __node:=name`, topic remaps `-r from:=to`, `-p name:=value`
//! (the value typed as YAML: `900` an integer, `900.0` a double, `true` a bool) and
//! `--params-file FILE` (the ROS 2 parameter YAML: `<node>: {ros__parameters: {…}}`, with node
//! keys `/**`, the fully qualified name, the base name, or `/**/base`; nested namespaces
//! allowed). Later rules win, in the order given, as in `rcl`.
//!
//! Names follow ROS 2: `~/x` is private (under the node's name), `x` relative (under its
//! namespace), `/x` absolute. The bridge's own topics are private (`~/jar_pose`, …); `/clock`,
//! `/tf`, `/tf_static`, `/diagnostics` and `/rosout` are absolute, as in rclcpp, so
//! `-r __ns:=/left` moves the node and its private topics only (`-r /tf:=tf` moves tf too).
//! The controller's and the monitor's name for the bridge is relative (`mill`), so the same
//! `-r __ns:=/left` places them beside it.

use std::path::{Path, PathBuf};

use yaml_rust2::{Yaml, YamlLoader};

/// A parameter value as given on the command line or in a parameters file.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(String),
    /// Arrays and maps (no parameter of the bridge takes one).
    Other(String),
}

impl std::fmt::Display for ParamValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Integer(i) => write!(f, "{i}"),
            ParamValue::Double(d) => write!(f, "{d:?}"),
            ParamValue::String(s) => write!(f, "{s:?}"),
            ParamValue::Other(s) => write!(f, "{s}"),
        }
    }
}

impl ParamValue {
    fn from_yaml(y: &Yaml) -> ParamValue {
        match y {
            Yaml::Boolean(b) => ParamValue::Bool(*b),
            Yaml::Integer(i) => ParamValue::Integer(*i),
            Yaml::Real(s) => s.parse::<f64>().map(ParamValue::Double).unwrap_or_else(|_| ParamValue::String(s.clone())),
            Yaml::String(s) => ParamValue::String(s.clone()),
            other => ParamValue::Other(yaml_text(other)),
        }
    }

    /// `-p name:=VALUE`: VALUE read as a YAML scalar, like `rcl` does.
    fn parse(text: &str) -> ParamValue {
        match YamlLoader::load_from_str(text) {
            Ok(docs) if docs.len() == 1 => ParamValue::from_yaml(&docs[0]),
            _ => ParamValue::String(text.to_string()),
        }
    }

    /// A number (integer or double) as f64.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            ParamValue::Integer(i) => Some(*i as f64),
            ParamValue::Double(d) => Some(*d),
            _ => None,
        }
    }
}

/// A YAML value as it would be written in flow style (`[1, 2]`, `{a: 1}`), for messages.
pub fn yaml_text(y: &Yaml) -> String {
    match y {
        Yaml::Real(s) => s.clone(),
        Yaml::Integer(i) => i.to_string(),
        Yaml::String(s) => format!("{s:?}"),
        Yaml::Boolean(b) => b.to_string(),
        Yaml::Array(a) => format!("[{}]", a.iter().map(yaml_text).collect::<Vec<_>>().join(", ")),
        Yaml::Hash(h) => format!("{{{}}}", h.iter().map(|(k, v)| format!("{}: {}", yaml_text(k), yaml_text(v))).collect::<Vec<_>>().join(", ")),
        Yaml::Alias(n) => format!("*{n}"),
        Yaml::Null => "null".into(),
        Yaml::BadValue => "(unreadable)".into(),
    }
}

/// One parameter assignment and where it came from (for error messages).
#[derive(Clone, Debug, PartialEq)]
pub struct ParamSet {
    pub name: String,
    pub value: ParamValue,
    /// `-p rpm:=900` or `params.yaml: /mill.ros__parameters.rpm`.
    pub origin: String,
}

/// What `--ros-args` said.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RosArgs {
    /// `-r __ns:=/ns`
    pub namespace: Option<String>,
    /// `-r __node:=name` (or `__name`)
    pub node: Option<String>,
    /// `-r from:=to`, in order.
    pub remaps: Vec<(String, String)>,
    /// `-p` rules, each at its position among the parameter files.
    params: Vec<ParamRule>,
}

#[derive(Clone, Debug, PartialEq)]
enum ParamRule {
    One(ParamSet),
    File(PathBuf),
}

#[derive(Debug, thiserror::Error)]
pub enum RosArgsError {
    #[error("--ros-args: {0}")]
    Usage(String),
    #[error("{file}: {message}")]
    ParamsFile { file: PathBuf, message: String },
}

fn usage(s: String) -> RosArgsError {
    RosArgsError::Usage(crate::config::visible(&s))
}

/// A YAML library message without its Rust debug text (`String("lab"): duplicated key` →
/// `"lab": duplicated key`).
fn undebug(message: &str) -> String {
    let mut s = message.to_string();
    for tag in ["String(", "Real(", "Integer(", "Boolean("] {
        while let Some(i) = s.find(tag) {
            let body = &s[i + tag.len()..];
            // The value runs to the `)` after its closing quote (strings) or the first `)`.
            let end = if body.starts_with('"') { body[1..].find("\")").map(|j| j + 2) } else { body.find(')') };
            let Some(end) = end else { break };
            s = format!("{}{}{}", &s[..i], &body[..end], &body[end + 1..]);
        }
    }
    crate::config::visible(&s)
}

/// This process's command line as text, or, for an argument that is not UTF-8 (which
/// `std::env::args` would panic on), a one-line error naming it, bytes escaped, and exit 2.
pub fn utf8_args_or_exit(program: &str) -> Vec<String> {
    match utf8_args(std::env::args_os()) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{program}: error: {e}");
            std::process::exit(2)
        }
    }
}

/// The arguments as text; the first that is not UTF-8 is refused, naming its place.
pub fn utf8_args(args: impl IntoIterator<Item = std::ffi::OsString>) -> Result<Vec<String>, String> {
    let text = |(k, a): (usize, std::ffi::OsString)| a.into_string().map_err(|a| format!("argument {k} is not UTF-8 text: {}", a.as_encoded_bytes().escape_ascii()));
    args.into_iter().enumerate().map(text).collect()
}

/// Splits a command line into (the program's own arguments, the ROS arguments): every
/// `--ros-args` opens a ROS block, `--` closes it. Returns `None` for the ROS part when there
/// was no `--ros-args`.
pub fn split_args(args: impl IntoIterator<Item = String>) -> (Vec<String>, Option<Vec<String>>) {
    let (mut own, mut ros) = (Vec::new(), None::<Vec<String>>);
    let mut in_ros = false;
    for a in args {
        if a == "--ros-args" {
            in_ros = true;
            ros.get_or_insert_with(Vec::new);
        } else if in_ros && a == "--" {
            in_ros = false;
        } else if in_ros {
            ros.as_mut().unwrap().push(a);
        } else {
            own.push(a);
        }
    }
    (own, ros)
}

impl RosArgs {
    /// Parses the arguments of the `--ros-args` blocks (without the `--ros-args` itself).
    pub fn parse(args: &[String]) -> Result<RosArgs, RosArgsError> {
        let mut r = RosArgs::default();
        let mut it = args.iter();
        while let Some(flag) = it.next() {
            let mut value = |what: &str| {
                it.next().cloned().ok_or_else(|| usage(format!("{flag} needs {what}")))
            };
            match flag.as_str() {
                "-r" | "--remap" => {
                    let rule = value("a rule FROM:=TO")?;
                    let (from, to) = rule
                        .split_once(":=")
                        .ok_or_else(|| usage(format!("-r {rule}: expected FROM:=TO, e.g. -r __ns:=/left")))?;
                    if from.contains(':') {
                        return Err(usage(format!(
                            "-r {rule}: node-specific remaps (node:from:=to) are not supported; give from:=to"
                        )));
                    }
                    match from {
                        "__ns" => {
                            if !valid_namespace(to) {
                                return Err(usage(format!(
                                    "-r __ns:={to}: expected an absolute namespace like /left (letters, digits, _)"
                                )));
                            }
                            r.namespace = Some(to.trim_end_matches('/').to_string());
                        }
                        "__node" | "__name" => {
                            if !valid_token(to) {
                                return Err(usage(format!(
                                    "-r {from}:={to}: expected a node name (letters, digits, _; not starting with a digit)"
                                )));
                            }
                            r.node = Some(to.to_string());
                        }
                        _ if from.starts_with("__") => {
                            return Err(usage(format!("-r {rule}: unknown special rule {from} (known: __ns, __node)")));
                        }
                        _ => {
                            for n in [from, to] {
                                if !valid_name(n) {
                                    return Err(usage(format!(
                                        "-r {rule}: {n:?} is not a ROS topic name (~/x, x or /x; letters, digits, _, /)"
                                    )));
                                }
                            }
                            r.remaps.push((from.to_string(), to.to_string()));
                        }
                    }
                }
                "-p" | "--param" => {
                    let rule = value("a rule NAME:=VALUE")?;
                    let (name, v) = rule
                        .split_once(":=")
                        .ok_or_else(|| usage(format!("-p {rule}: expected NAME:=VALUE, e.g. -p rpm:=900.0")))?;
                    if name.is_empty() {
                        return Err(usage(format!("-p {rule}: empty parameter name")));
                    }
                    r.params.push(ParamRule::One(ParamSet {
                        name: name.to_string(),
                        value: ParamValue::parse(v),
                        origin: format!("-p {rule}"),
                    }));
                }
                "--params-file" => r.params.push(ParamRule::File(PathBuf::from(value("a file")?))),
                other => {
                    return Err(usage(format!(
                        "unsupported argument {other:?} (supported: -r/--remap, -p/--param, --params-file)"
                    )));
                }
            }
        }
        Ok(r)
    }

    /// The node's fully qualified name after `__ns` and `__node`, given the configured one.
    pub fn node_name(&self, configured: &str) -> String {
        let (ns, base) = split_fqn(configured);
        let ns = self.namespace.clone().unwrap_or(ns);
        let base = self.node.clone().unwrap_or(base);
        join(&ns, &base)
    }

    /// The parameter assignments for the node `fqn`, in order (files read here).
    pub fn params_for(&self, fqn: &str) -> Result<Vec<ParamSet>, RosArgsError> {
        let mut out = Vec::new();
        for rule in &self.params {
            match rule {
                ParamRule::One(p) => out.push(p.clone()),
                ParamRule::File(f) => out.extend(params_file(f, fqn)?),
            }
        }
        Ok(out)
    }
}

/// Reads the parameters a ROS 2 parameters file gives the node `fqn`.
pub fn params_file(file: &Path, fqn: &str) -> Result<Vec<ParamSet>, RosArgsError> {
    let bad = |message: String| RosArgsError::ParamsFile { file: file.to_path_buf(), message };
    let bytes = read_params_file(file).map_err(|e| bad(format!("cannot read: {e}")))?;
    params_text(params_file_text(&bytes, file)?, file, fqn)
}

/// `bytes` of the parameters `file` as text, or the line and column where they stop being UTF-8.
pub fn params_file_text<'a>(bytes: &'a [u8], file: &Path) -> Result<&'a str, RosArgsError> {
    crate::config::utf8(bytes).map_err(|(line, column, m)| RosArgsError::ParamsFile { file: file.to_path_buf(), message: format!("line {line}, column {column}: {m}") })
}

/// Most bytes of a parameters file (a device or a pipe given as one is refused too).
pub const MAX_PARAMS_FILE_BYTES: u64 = 1 << 20;

fn read_params_file(file: &Path) -> std::io::Result<Vec<u8>> {
    let m = std::fs::metadata(file)?;
    if !m.is_file() || m.len() > MAX_PARAMS_FILE_BYTES {
        let why = if m.is_file() { format!("{} bytes, at most {MAX_PARAMS_FILE_BYTES}", m.len()) } else { "not a regular file".into() };
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, why));
    }
    std::fs::read(file)
}

/// The parameters the text of a parameters file (`file` names it in errors) gives `fqn`.
pub fn params_text(text: &str, file: &Path, fqn: &str) -> Result<Vec<ParamSet>, RosArgsError> {
    let bad = |message: String| RosArgsError::ParamsFile { file: file.to_path_buf(), message };
    let docs = YamlLoader::load_from_str(text).map_err(|e| bad(format!("not YAML: {}", undebug(&e.to_string()))))?;
    let mut out = Vec::new();
    for doc in &docs {
        let Yaml::Hash(top) = doc else {
            return Err(bad("expected a map of node names, e.g. \"/mill: {ros__parameters: {rpm: 900.0}}\"".into()));
        };
        walk_nodes(top, String::new(), fqn, file, &mut out).map_err(bad)?;
    }
    Ok(out)
}

fn walk_nodes(
    map: &yaml_rust2::yaml::Hash,
    prefix: String,
    fqn: &str,
    file: &Path,
    out: &mut Vec<ParamSet>,
) -> Result<(), String> {
    for (k, v) in map {
        let Yaml::String(key) = k else {
            return Err(format!("key {} under `{prefix}`: expected a node or namespace name", yaml_text(k)));
        };
        if key == "ros__parameters" {
            let Yaml::Hash(params) = v else {
                return Err(format!("`{prefix}.ros__parameters`: expected a map of parameter names to values"));
            };
            if node_key_matches(&prefix, fqn) {
                flatten_params(params, "", &prefix, file, out)?;
            }
            continue;
        }
        let Yaml::Hash(inner) = v else {
            return Err(format!("`{}`: expected ros__parameters or a nested node name", join_key(&prefix, key)));
        };
        walk_nodes(inner, join_key(&prefix, key), fqn, file, out)?;
    }
    Ok(())
}

fn flatten_params(
    map: &yaml_rust2::yaml::Hash,
    prefix: &str,
    node_key: &str,
    file: &Path,
    out: &mut Vec<ParamSet>,
) -> Result<(), String> {
    for (k, v) in map {
        let name = match k {
            Yaml::String(s) => s.clone(),
            other => yaml_text(other),
        };
        let name = if prefix.is_empty() { name } else { format!("{prefix}.{name}") };
        match v {
            // Nested maps are dotted parameter names (a.b: 1 is parameter "a.b").
            Yaml::Hash(inner) => flatten_params(inner, &name, node_key, file, out)?,
            _ => out.push(ParamSet {
                name: name.clone(),
                value: ParamValue::from_yaml(v),
                origin: format!("{}: {node_key}.ros__parameters.{name}", file.display()),
            }),
        }
    }
    Ok(())
}

fn join_key(prefix: &str, key: &str) -> String {
    if prefix.is_empty() { key.to_string() } else { format!("{}/{}", prefix.trim_end_matches('/'), key.trim_start_matches('/')) }
}

/// Does a parameters-file node key (`/**`, `/ns/node`, `node`, `/**/node`) name `fqn`?
fn node_key_matches(key: &str, fqn: &str) -> bool {
    let key = key.trim_end_matches('/');
    let base = fqn.rsplit('/').next().unwrap_or(fqn);
    match key {
        "/**" | "**" => true,
        k if k == fqn => true,
        k if !k.starts_with('/') && !k.contains('/') => k == base,
        k => {
            if let Some(rest) = k.strip_prefix("/**/") {
                fqn.ends_with(&format!("/{rest}"))
            } else {
                false
            }
        }
    }
}

/// Resolves a ROS name for the node `fqn`: `~/x` → `fqn/x`, `/x` → `/x`, `x` → `<ns>/x`.
pub fn resolve(name: &str, fqn: &str) -> String {
    if let Some(rest) = name.strip_prefix("~/") {
        format!("{}/{rest}", fqn.trim_end_matches('/'))
    } else if name == "~" {
        fqn.to_string()
    } else if name.starts_with('/') {
        name.to_string()
    } else {
        let (ns, _) = split_fqn(fqn);
        format!("{}/{name}", ns.trim_end_matches('/'))
    }
}

/// The name a topic is published under: `name` resolved, then remapped by the first rule
/// whose resolved `from` equals it (resolved `to`). Also returns the index of that rule.
pub fn remapped(name: &str, fqn: &str, remaps: &[(String, String)]) -> (String, Option<usize>) {
    let resolved = resolve(name, fqn);
    for (i, (from, to)) in remaps.iter().enumerate() {
        if resolve(from, fqn) == resolved {
            return (resolve(to, fqn), Some(i));
        }
    }
    (resolved, None)
}

/// (namespace, base name) of a fully qualified node name: `/lab/mill` → (`/lab`, `mill`).
pub fn split_fqn(fqn: &str) -> (String, String) {
    match fqn.rsplit_once('/') {
        Some(("", b)) => ("/".into(), b.into()),
        Some((ns, b)) => (ns.into(), b.into()),
        None => ("/".into(), fqn.into()),
    }
}

/// The logger name rclcpp gives the node `fqn` on `/rosout`: without the leading slash, dots
/// for slashes (`/m2/mill` → `m2.mill`).
pub fn logger_name(fqn: &str) -> String {
    fqn.trim_start_matches('/').replace('/', ".")
}

fn join(ns: &str, base: &str) -> String {
    format!("{}/{base}", ns.trim_end_matches('/'))
}

fn valid_token(t: &str) -> bool {
    !t.is_empty()
        && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && t.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && !t.contains("__")
}

fn valid_namespace(ns: &str) -> bool {
    // `//` is no namespace (nothing between its slashes), nor any other run of slashes but `/`.
    ns == "/" || (ns.starts_with('/') && ns.trim_end_matches('/').get(1..).is_some_and(|body| body.split('/').all(valid_token)))
}

fn valid_name(n: &str) -> bool {
    let body = n.strip_prefix("~/").or_else(|| n.strip_prefix('/')).unwrap_or(n);
    !body.is_empty() && body.split('/').all(valid_token)
}

/// The DDS domain: the configuration's `ros.domain_id` if set, else `ROS_DOMAIN_ID` (unset or
/// empty: 0), as ROS 2 does.
pub fn domain_id(configured: Option<u16>, env: Option<&str>) -> Result<u16, String> {
    if let Some(d) = configured {
        return Ok(d);
    }
    match env.map(str::trim) {
        None | Some("") => Ok(0),
        Some(v) => match v.parse::<u16>() {
            Ok(d) if d <= 232 => Ok(d),
            _ => Err(format!("ROS_DOMAIN_ID = {v:?}: expected a DDS domain id in 0..=232")),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn an_argument_that_is_not_utf8_is_refused_naming_it() {
        use std::os::unix::ffi::OsStringExt;
        let args = vec!["millstone-bridge".into(), std::ffi::OsString::from_vec(b"x\xffy.toml".to_vec())];
        assert_eq!(super::utf8_args(args), Err("argument 1 is not UTF-8 text: x\\xffy.toml".to_string()));
        assert_eq!(super::utf8_args(["a".into(), "é".into()]), Ok(vec!["a".to_string(), "é".to_string()]));
    }

    #[test]
    fn splits_ros_blocks_from_the_programs_arguments() {
        let (own, ros) =
            split_args(args("bridge.toml --realtime --ros-args -r __ns:=/left -- --duration 1 --ros-args -p rpm:=9"));
        assert_eq!(own, args("bridge.toml --realtime --duration 1"));
        assert_eq!(ros.unwrap(), args("-r __ns:=/left -p rpm:=9"));
        assert_eq!(split_args(args("a b")).1, None);
    }

    #[test]
    fn names_remaps_and_typed_params() {
        let r = RosArgs::parse(&args("-r __ns:=/left -r __node:=m2 -r ~/jar_pose:=/pose -p rpm:=900 -p x:=9.5 -p b:=true"))
            .unwrap();
        let fqn = r.node_name("/mill");
        assert_eq!(fqn, "/left/m2");
        assert_eq!(r.node_name("/lab/mill"), "/left/m2");
        assert_eq!(RosArgs::default().node_name("/lab/mill"), "/lab/mill");
        assert_eq!(remapped("~/jar_pose", &fqn, &r.remaps), ("/pose".to_string(), Some(0)));
        assert_eq!(remapped("~/balls", &fqn, &r.remaps), ("/left/m2/balls".to_string(), None));
        assert_eq!(remapped("/clock", &fqn, &r.remaps).0, "/clock");
        // nav2's way to namespace tf: remap the absolute name to a relative one.
        let tf_rules = [("/tf".to_string(), "tf".to_string())];
        assert_eq!(remapped("/tf", &fqn, &tf_rules), ("/left/tf".to_string(), Some(0)));
        assert_eq!(resolve("mill", "/left/millstone_controller"), "/left/mill");
        assert_eq!((logger_name("/left/m2"), logger_name("/mill")), ("left.m2".to_string(), "mill".to_string()));
        let p = r.params_for(&fqn).unwrap();
        let vals: Vec<_> = p.iter().map(|p| (p.name.as_str(), p.value.clone())).collect();
        assert_eq!(
            vals,
            vec![("rpm", ParamValue::Integer(900)), ("x", ParamValue::Double(9.5)), ("b", ParamValue::Bool(true))]
        );
    }

    #[test]
    fn bad_arguments_say_what_was_expected() {
        for (a, want) in [
            ("-r __ns:=left", "absolute namespace"),
            ("-r jar_pose", "FROM:=TO"),
            ("-p rpm", "NAME:=VALUE"),
            ("-r __node:=2x", "node name"),
            ("--enclave /x", "unsupported argument"),
            ("-r", "needs a rule"),
            ("-r a-b:=c", "not a ROS topic name"),
        ] {
            let e = RosArgs::parse(&args(a)).unwrap_err().to_string();
            assert!(e.contains(want), "{a}: {e}");
        }
    }

    #[test]
    fn params_file_picks_the_nodes_sections_in_order() {
        let dir = std::env::temp_dir().join(format!("millstone-rosargs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("p.yaml");
        std::fs::write(
            &f,
            "/**:\n  ros__parameters:\n    rpm: 100.0\n/left/mill:\n  ros__parameters:\n    rpm: 800\n\
             /right/mill:\n  ros__parameters:\n    rpm: 5.0\n/left:\n  mill:\n    ros__parameters:\n      a:\n        b: x\n\
             mill:\n  ros__parameters:\n    c: 1\n",
        )
        .unwrap();
        let r = RosArgs::parse(&["-p".into(), "rpm:=1.5".into(), "--params-file".into(), f.display().to_string()]).unwrap();
        let p = r.params_for("/left/mill").unwrap();
        let got: Vec<_> = p.iter().map(|p| format!("{}={}", p.name, p.value)).collect();
        assert_eq!(got, ["rpm=1.5", "rpm=100.0", "rpm=800", "a.b=\"x\"", "c=1"]);
        assert!(p[2].origin.contains("/left/mill.ros__parameters.rpm"), "{}", p[2].origin);
        std::fs::write(&f, "- 1\n- 2\n").unwrap();
        let e = params_file(&f, "/mill").unwrap_err().to_string();
        assert!(e.starts_with(&f.display().to_string()) && e.contains("map of node names"), "{e}");
        let e = params_file(&dir.join("missing.yaml"), "/mill").unwrap_err().to_string();
        assert!(e.contains("missing.yaml: cannot read"), "{e}");
    }

    #[test]
    fn domain_from_config_else_environment() {
        assert_eq!(domain_id(Some(3), Some("9")), Ok(3));
        assert_eq!(domain_id(None, Some("9")), Ok(9));
        assert_eq!(domain_id(None, None), Ok(0));
        assert_eq!(domain_id(None, Some("")), Ok(0));
        assert!(domain_id(None, Some("300")).unwrap_err().contains("ROS_DOMAIN_ID = \"300\""));
    }
}
