//! The generated bindings against the compiled layout: the committed Python module and C
//! header equal what the field tables generate (`BLESS=1` rewrites them), and both, built
//! by their own toolchains (CPython's ctypes, the system C and C++ compilers), place every
//! field at the offset and size the Rust payload has.

use bus_schema::bindings::{c_header, python_module, C_PATH, PYTHON_PATH};
use bus_schema::doc::all_payloads;
use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

fn committed(rel: &str, generated: &str) {
    let p = root().join(rel);
    if std::env::var_os("BLESS").is_some() {
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, generated).unwrap();
    }
    let on_disk = std::fs::read_to_string(&p)
        .unwrap_or_else(|e| panic!("{}: {e} (generate it with BLESS=1)", p.display()));
    assert!(
        on_disk == generated,
        "{rel} is out of date with the field tables; regenerate it with `BLESS=1 cargo test -p bus-schema --test bindings`"
    );
}

/// `name size [field offset size]...` per payload, one line each: what every toolchain
/// must print.
fn expected_layout() -> String {
    let mut s = String::new();
    for p in all_payloads() {
        s.push_str(&format!("{} {}", p.base, p.size));
        for f in p.fields {
            s.push_str(&format!(" {} {} {}", f.name, f.offset, f.size));
        }
        s.push('\n');
    }
    s
}

#[test]
fn the_committed_bindings_are_generated_from_the_field_tables() {
    committed(PYTHON_PATH, &python_module());
    committed(C_PATH, &c_header());
}

#[test]
fn python_ctypes_structures_match_the_compiled_layout() {
    let dir = root().join("bindings/python");
    let script = format!(
        r#"
import ctypes, sys
sys.path.insert(0, {dir:?})
from ghv_bus import messages as m
for name in {names:?}:
    t = getattr(m, name)
    parts = [name, str(ctypes.sizeof(t))]
    for f, _ in t._fields_:
        d = getattr(t, f)
        parts += [f, str(d.offset), str(d.size)]
    assert ctypes.sizeof(t) == t.SIZE, name
    assert t.type_name().startswith("ghv." + name + ".v"), name
    print(" ".join(parts))
"#,
        dir = dir.display().to_string(),
        names = all_payloads().iter().map(|p| p.base).collect::<Vec<_>>()
    );
    let o = Command::new("python3")
        .args(["-c", &script])
        .output()
        .expect("python3 runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(String::from_utf8_lossy(&o.stdout), expected_layout());
}

#[test]
fn the_c_header_matches_the_compiled_layout_in_c_and_cxx() {
    let tmp = std::env::temp_dir().join(format!("ghv-bindings-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let mut body = String::from(
        "#include <stdio.h>\n#include <stddef.h>\n#include \"ghv_bus.h\"\nint main(void) {\n",
    );
    for p in all_payloads() {
        body.push_str(&format!(
            "    printf(\"{0} %zu\", sizeof(ghv_{0}));\n",
            p.base
        ));
        for f in p.fields {
            body.push_str(&format!(
                "    printf(\" {1} %zu %zu\", offsetof(ghv_{0}, {1}), sizeof(((ghv_{0}*)0)->{1}));\n",
                p.base, f.name
            ));
        }
        body.push_str("    printf(\"\\n\");\n");
    }
    body.push_str("    return 0;\n}\n");
    let include = root().join("bindings/c");
    for (compiler, ext, std) in [("cc", "c", "-std=c11"), ("c++", "cpp", "-std=c++17")] {
        let src = tmp.join(format!("layout.{ext}"));
        let exe = tmp.join(format!("layout_{ext}"));
        std::fs::write(&src, &body).unwrap();
        let o = Command::new(compiler)
            .args([std, "-Wall", "-Werror", "-I"])
            .arg(&include)
            .arg(&src)
            .arg("-o")
            .arg(&exe)
            .output()
            .unwrap_or_else(|e| panic!("{compiler}: {e}"));
        assert!(
            o.status.success(),
            "{compiler}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let out = Command::new(&exe).output().unwrap();
        assert_eq!(
            String::from_utf8_lossy(&out.stdout),
            expected_layout(),
            "{compiler}"
        );
    }
}
