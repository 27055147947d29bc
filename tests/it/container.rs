//! Issue 23 item 9: the image's instructions work as written. No Docker daemon runs here, so
//! the binary is run as the image runs it: with the `ENV` and `CMD` read from
//! `docker/Dockerfile` itself, its paths mapped to the files the image copies there
//! (`/etc/aerorom/config.toml` is `config/default.toml`, or the mounted file), `/data` to a
//! temporary directory and the published port to a free one.

use std::path::Path;
use std::process::{Command, Stdio};

use crate::support::server::Server;

struct Image {
    env: Vec<(String, String)>,
    cmd: Vec<String>,
}

/// The `ENV` pairs and the `CMD` array of the runtime stage, as Docker reads them (one
/// instruction may continue over lines ending in `\`).
fn read_dockerfile() -> Image {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docker/Dockerfile"))
            .unwrap();
    let joined = text.replace("\\\n", " ");
    let runtime = joined.rsplit_once("\nFROM ").expect("a runtime stage").1;
    let mut image = Image {
        env: Vec::new(),
        cmd: Vec::new(),
    };
    for line in runtime.lines() {
        if let Some(pairs) = line.strip_prefix("ENV ") {
            for pair in pairs.split_whitespace() {
                let (k, v) = pair.split_once('=').expect("ENV KEY=VALUE");
                image.env.push((k.to_string(), v.to_string()));
            }
        } else if let Some(cmd) = line.strip_prefix("CMD ") {
            image.cmd = serde_json::from_str(cmd).expect("CMD in exec form");
        }
    }
    assert!(
        runtime.contains("COPY config/default.toml /etc/aerorom/config.toml"),
        "the mapping below assumes the image's configuration is config/default.toml"
    );
    image
}

/// The image's environment and command on this machine, with `config` in the place of
/// /etc/aerorom/config.toml and `data` in the place of /data.
fn as_run_here(image: &Image, config: &Path, data: &Path) -> (Vec<(String, String)>, Vec<String>) {
    let map = |value: &str| {
        value
            .replace("/etc/aerorom/config.toml", &config.display().to_string())
            .replace("/data", &data.display().to_string())
            // the published port: a free one, whatever the image's is
            .replace(":8080", ":0")
    };
    let env = image.env.iter().map(|(k, v)| (k.clone(), map(v))).collect();
    let cmd = image.cmd.iter().map(|a| map(a)).collect();
    (env, cmd)
}

fn default_config() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("config/default.toml")
}

#[test]
fn the_image_listens_beyond_loopback_on_the_data_volume() {
    let image = read_dockerfile();
    let listen = image
        .env
        .iter()
        .find(|(k, _)| k == "AEROROM_LISTEN")
        .map(|(_, v)| v.as_str());
    assert_eq!(listen, Some("0.0.0.0:8080"));
    assert_eq!(image.cmd[0], "serve");
}

#[test]
fn the_image_without_tokens_or_the_open_switch_refuses_and_says_both_ways_out() {
    let image = read_dockerfile();
    let data = tempfile::tempdir().unwrap();
    let (env, cmd) = as_run_here(&image, &default_config(), data.path());
    let output = Command::new(env!("CARGO_BIN_EXE_aerorom"))
        .args(&cmd)
        .envs(env)
        .env_remove("AEROROM_AUTH__ALLOW_OPEN_BEYOND_LOOPBACK")
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("[[auth.tokens]]"), "{stderr}");
    assert!(stderr.contains("allow_open_beyond_loopback"), "{stderr}");
}

/// `docker run -p 127.0.0.1:8080:8080 -e AEROROM_AUTH__ALLOW_OPEN_BEYOND_LOOPBACK=true …`
#[tokio::test]
async fn the_image_with_the_documented_open_switch_serves() {
    let image = read_dockerfile();
    let data = tempfile::tempdir().unwrap();
    let (mut env, cmd) = as_run_here(&image, &default_config(), data.path());
    env.push((
        "AEROROM_AUTH__ALLOW_OPEN_BEYOND_LOOPBACK".into(),
        "true".into(),
    ));
    let server = start_as_image(&env, &cmd);
    let r = server.get("/v1/datasets").await;
    assert_eq!(r.status(), 200);
    assert!(
        data.path().join("aerorom.db").exists(),
        "the store is on the volume"
    );
}

/// `docker run -v "$PWD/aerorom.toml:/etc/aerorom/config.toml:ro" …` with a token file made by
/// `aerorom token create`, as the Dockerfile's comment says.
#[tokio::test]
async fn the_image_with_a_mounted_token_file_serves_with_tokens() {
    let image = read_dockerfile();
    let created = Command::new(env!("CARGO_BIN_EXE_aerorom"))
        .args([
            "token",
            "create",
            "--name",
            "ci",
            "--tenant",
            "wing",
            "--scopes",
            "read,write",
        ])
        .output()
        .unwrap();
    assert!(created.status.success());
    let token: serde_json::Value = serde_json::from_slice(&created.stdout).unwrap();
    let mounted = tempfile::tempdir().unwrap();
    let config = mounted.path().join("aerorom.toml");
    std::fs::write(&config, token["config"].as_str().unwrap()).unwrap();
    let data = tempfile::tempdir().unwrap();
    let (env, cmd) = as_run_here(&image, &config, data.path());
    let server = start_as_image(&env, &cmd);
    assert_eq!(server.get("/v1/datasets").await.status(), 401);
    let r = server
        .client
        .get(server.url("/v1/datasets"))
        .bearer_auth(token["secret"].as_str().unwrap())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
}

/// The server helper with the image's environment (which overrides the helper's own listen
/// address and store) and the image's command after `serve`.
fn start_as_image(env: &[(String, String)], cmd: &[String]) -> Server {
    assert_eq!(cmd[0], "serve");
    let env: Vec<(&str, &str)> = env.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
    let args: Vec<&str> = cmd[1..].iter().map(String::as_str).collect();
    let mut server = Server::start_with_args(&env, &args);
    // it printed 0.0.0.0:PORT; a client reaches it on loopback
    server.base = server.base.replace("0.0.0.0", "127.0.0.1");
    server
}
