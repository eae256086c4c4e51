import re, sys
root = "/work/main/"
def edit(path, fn):
    s = open(root + path).read()
    t = fn(s)
    if t == s:
        print("UNCHANGED", path); return
    open(root + path, "w").write(t); print("edited", path)

def add_deps(s, deps):
    # add after the [dependencies] header
    lines = "".join(f"{d}.workspace = true\n" for d in deps if not re.search(rf"^{d}[ .]", s, re.M))
    return s.replace("[dependencies]\n", "[dependencies]\n" + lines, 1)

def add_dev(s, deps):
    lines = "".join(f"{d}.workspace = true\n" for d in deps if not re.search(rf"^{d}[ .]", s, re.M))
    return s.replace("[dev-dependencies]\n", "[dev-dependencies]\n" + lines, 1)

def add_mod(s):
    if "pub mod viewer;" in s: return s
    mods = list(re.finditer(r"^pub mod \w+;\n", s, re.M))
    last = mods[-1]
    # keep alphabetical: insert before the first module name > viewer, else after the last
    for m in mods:
        if m.group(0) > "pub mod viewer;\n":
            return s[:m.start()] + "pub mod viewer;\n" + s[m.start():]
    return s[:last.end()] + "pub mod viewer;\n" + s[last.end():]

which = sys.argv[1]
if which == "ingest":
    edit("ingest/Cargo.toml", lambda s: add_dev(add_deps(s, ["rerun", "viewer_blueprints"]), ["testkit", "serde_json"]))
    edit("ingest/src/lib.rs", add_mod)
if which == "learn":
    edit("learn/Cargo.toml", lambda s: add_dev(add_deps(s, ["rerun", "viewer_blueprints"]), ["testkit", "serde_json"]))
    edit("learn/src/lib.rs", add_mod)
if which == "replay":
    def rp(s):
        s = add_dev(add_deps(s, ["rerun", "viewer_blueprints", "learn"]), ["testkit", "serde_json"])
        if 'name = "rerun_log"' not in s:
            s = s.replace("[[bench]]\n", '[[bench]]\nname = "rerun_log"\nharness = false\n\n[[bench]]\n', 1)
        return s
    edit("replay/Cargo.toml", rp)
    edit("replay/src/lib.rs", add_mod)
