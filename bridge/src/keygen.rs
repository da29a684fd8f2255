//! `ghv zenoh keygen DIR`: a CA, a certificate for each end of a link, and the two zenoh
//! configuration files that use them (TLS with client certificates: each end proves who
//! it is to the other).

use crate::BridgeError;
use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, KeyPair,
    KeyUsagePurpose,
};
use std::path::{Path, PathBuf};

/// What `keygen` wrote.
#[derive(Debug, Clone)]
pub struct Written {
    /// Every file, in writing order.
    pub files: Vec<PathBuf>,
}

fn rc(e: rcgen::Error) -> BridgeError {
    BridgeError::Usage(format!("certificate: {e}"))
}

/// Writes `ca.pem`, `listen.pem`/`listen-key.pem`, `connect.pem`/`connect-key.pem`,
/// `listen.json5` and `connect.json5` into `dir` (created; refused if any of them is
/// already there: keys are never overwritten). `hosts` are the names and addresses the
/// listening end is reached at (its certificate's subject alternative names).
pub fn keygen(dir: &Path, hosts: &[String]) -> Result<Written, BridgeError> {
    let names = [
        "ca.pem",
        "ca-key.pem",
        "listen.pem",
        "listen-key.pem",
        "connect.pem",
        "connect-key.pem",
        "listen.json5",
        "connect.json5",
    ];
    for n in names {
        if dir.join(n).exists() {
            return Err(BridgeError::Usage(format!(
                "{}: already exists; keygen never overwrites keys (choose an empty folder)",
                dir.join(n).display()
            )));
        }
    }
    if hosts.is_empty() {
        return Err(BridgeError::Usage(
            "--host: name at least one address or name the listening host is reached at".into(),
        ));
    }
    std::fs::create_dir_all(dir).map_err(|err| BridgeError::Io {
        path: dir.display().to_string(),
        err,
    })?;
    let dir = std::fs::canonicalize(dir).map_err(|err| BridgeError::Io {
        path: dir.display().to_string(),
        err,
    })?;
    let mut ca = CertificateParams::new(Vec::<String>::new()).map_err(rc)?;
    ca.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    ca.distinguished_name
        .push(DnType::CommonName, "ghv zenoh link CA");
    ca.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    let ca_key = KeyPair::generate().map_err(rc)?;
    let ca_cert = ca.self_signed(&ca_key).map_err(rc)?;
    let leaf = |cn: &str,
                sans: Vec<String>,
                usage: ExtendedKeyUsagePurpose|
     -> Result<(String, String), BridgeError> {
        let mut p = CertificateParams::new(sans).map_err(rc)?;
        p.distinguished_name.push(DnType::CommonName, cn);
        p.key_usages = vec![
            KeyUsagePurpose::DigitalSignature,
            KeyUsagePurpose::KeyEncipherment,
        ];
        p.extended_key_usages = vec![usage];
        let key = KeyPair::generate().map_err(rc)?;
        let cert = p.signed_by(&key, &ca_cert, &ca_key).map_err(rc)?;
        Ok((cert.pem(), key.serialize_pem()))
    };
    let (listen_pem, listen_key) = leaf(
        "ghv run",
        hosts.to_vec(),
        ExtendedKeyUsagePurpose::ServerAuth,
    )?;
    let (connect_pem, connect_key) = leaf(
        "ghv join",
        vec!["ghv-join".into()],
        ExtendedKeyUsagePurpose::ClientAuth,
    )?;
    let p = |n: &str| dir.join(n).display().to_string();
    let tls = |own: &str| {
        format!(
            "{{\n  // Written by `ghv zenoh keygen`: TLS with client certificates. Keep the *-key.pem\n  // files private; the other end needs its own file of this folder.\n  transport: {{\n    link: {{\n      tls: {{\n        root_ca_certificate: {ca},\n        enable_mtls: true,\n        {own}_private_key: {key},\n        {own}_certificate: {cert},\n        // The listening end's certificate names {hosts}.\n        verify_name_on_connect: true,\n      }},\n    }},\n  }},\n}}\n",
            ca = serde_json::to_string(&p("ca.pem")).expect("str"),
            key = serde_json::to_string(&p(&format!("{own}-key.pem"))).expect("str"),
            cert = serde_json::to_string(&p(&format!("{own}.pem"))).expect("str"),
            hosts = hosts.join(", "),
        )
    };
    let contents = [
        ("ca.pem", ca_cert.pem()),
        ("ca-key.pem", ca_key.serialize_pem()),
        ("listen.pem", listen_pem),
        ("listen-key.pem", listen_key),
        ("connect.pem", connect_pem),
        ("connect-key.pem", connect_key),
        ("listen.json5", tls("listen")),
        ("connect.json5", tls("connect")),
    ];
    let mut files = Vec::new();
    for (n, text) in contents {
        let path = dir.join(n);
        write_private(&path, &text, n.ends_with("-key.pem"))?;
        files.push(path);
    }
    Ok(Written { files })
}

fn write_private(path: &Path, text: &str, secret: bool) -> Result<(), BridgeError> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let io = |err| BridgeError::Io {
        path: path.display().to_string(),
        err,
    };
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(if secret { 0o600 } else { 0o644 })
        .open(path)
        .map_err(io)?;
    f.write_all(text.as_bytes()).map_err(io)?;
    f.sync_all().map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keygen_writes_configs_zenoh_reads_and_never_overwrites() {
        let d = std::env::temp_dir().join(format!("ghv-keygen-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        let w = keygen(&d, &["127.0.0.1".into(), "localhost".into()]).unwrap();
        assert_eq!(w.files.len(), 8);
        for (f, end) in [
            ("listen.json5", crate::link::End::Listen),
            ("connect.json5", crate::link::End::Connect),
        ] {
            let cfg = zenoh::Config::from_file(d.join(f)).unwrap();
            assert!(crate::link::credentials(&cfg, end).mtls, "{f}");
        }
        let e = keygen(&d, &["127.0.0.1".into()]).unwrap_err().to_string();
        assert!(e.contains("never overwrites"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
