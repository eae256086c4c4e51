import sys
root = "/work/main/"
def edit(path, pairs):
    s = open(root + path).read()
    for old, new in pairs:
        if new in s:
            continue
        if s.count(old) != 1:
            sys.exit(f"{path}: anchor not unique/found ({s.count(old)}): {old[:60]!r}")
        s = s.replace(old, new)
    open(root + path, "w").write(s)
    print("edited", path)

which = sys.argv[1]
if which == "ingest":
    edit("ingest/src/main.rs", [
        ("""    /// More log output on stderr (-v debug, -vv trace); RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count)]
    verbose: u8,
}""", """    /// More log output on stderr (-v debug, -vv trace); RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count)]
    verbose: u8,

    #[command(flatten)]
    viewer: viewer_blueprints::ViewerArgs,
}"""),
        ("""    let output = AtomicOutput::create(output_path, &[cli.input.as_path(), content.as_path()])?;
""", """    let output = AtomicOutput::create(output_path, &[cli.input.as_path(), content.as_path()])?;
    // Opened before the work so that a missing viewer or a bad --rrd path fails fast.
    let viewer = cli
        .viewer
        .target()
        .map(|t| {
            let id = format!("cdsp-ingest:{}", cli.input.display());
            viewer_blueprints::Viewer::open(&t, viewer_blueprints::Layout::Ingest, &id, &[cli.input.as_path(), content.as_path(), output_path])
        })
        .transpose()?;
"""),
        ("""    writer.finish()?.commit()?;
    tracing::info!(
        "wrote {} demonstrations to {}",
        outcome.demos.len(),
        output_path.display()
    );
""", """    writer.finish()?.commit()?;
    tracing::info!(
        "wrote {} demonstrations to {}",
        outcome.demos.len(),
        output_path.display()
    );
    if let Some(viewer) = viewer {
        ingest::viewer::log_ingest(viewer.stream(), &recording, &outcome)?;
        viewer.finish()?;
        tracing::info!("sent the Rerun recording");
    }
"""),
    ])
if which == "learn":
    edit("learn/src/main.rs", [
        ("""    /// Where to write the model (model.mcap); never the input file.
    #[arg(short, long, value_name = "MODEL", required = true)]
    output: Option<PathBuf>,
""", """    /// Where to write the model (model.mcap); never the input file.
    #[arg(short, long, value_name = "MODEL", required = true)]
    output: Option<PathBuf>,
    #[command(flatten)]
    viewer: viewer_blueprints::ViewerArgs,
"""),
        ("""    let set = ingest::read_demonstrations(&input)
        .with_context(|| format!("reading {}", input.display()))?;
""", """    // Opened before the work so that a missing viewer or a bad --rrd path fails fast.
    let viewer = args
        .viewer
        .target()
        .map(|t| {
            let id = format!("cdsp-learn:{}", input.display());
            viewer_blueprints::Viewer::open(&t, viewer_blueprints::Layout::Learn, &id, &[input.as_path(), output.as_path()])
        })
        .transpose()?;
    let set = ingest::read_demonstrations(&input)
        .with_context(|| format!("reading {}", input.display()))?;
"""),
        ("""    write_learned(&output, &learned, &set, &[&input])?;
""", """    write_learned(&output, &learned, &set, &[&input])?;
    if let Some(viewer) = viewer {
        learn::viewer::log_model(viewer.stream(), &learned.model, &learned.training.demos, &learned.progress)?;
        viewer.finish()?;
        tracing::info!("sent the Rerun recording");
    }
"""),
    ])
if which == "replay":
    edit("replay/src/main.rs", [
        ("""    /// Replay a model whose contraction certificate is missing or does not verify (e.g. one fitted
""", """    #[command(flatten)]
    viewer: viewer_blueprints::ViewerArgs,

    /// Replay a model whose contraction certificate is missing or does not verify (e.g. one fitted
"""),
        ("""    if args.output.is_none() && args.plot.is_none() {
        bail!("nothing to write: give -o OUT.mcap and/or --plot OUT.png");
    }
""", """    if args.output.is_none() && args.plot.is_none() && args.viewer.target().is_none() {
        bail!("nothing to write: give -o OUT.mcap, --plot OUT.png and/or --rrd/--spawn/--connect");
    }
    // Opened before the work so that a missing viewer or a bad --rrd path fails fast.
    let viewer = args
        .viewer
        .target()
        .map(|t| {
            let outputs = [Some(args.model.as_path()), args.task.as_deref(), args.obstacles.as_deref(), args.output.as_deref(), args.plot.as_deref()];
            let not_these: Vec<&Path> = outputs.into_iter().flatten().collect();
            let id = format!("cdsp-replay:{}", args.model.display());
            viewer_blueprints::Viewer::open(&t, viewer_blueprints::Layout::Replay, &id, &not_these)
        })
        .transpose()?;
"""),
        ("""        plot::save(&replay, Some(&loaded.model), png, &inputs)?;
        info!("wrote {}", png.display());
    }
""", """        plot::save(&replay, Some(&loaded.model), png, &inputs)?;
        info!("wrote {}", png.display());
    }
    if let Some(viewer) = viewer {
        replay::viewer::log_replay(viewer.stream(), &replay)?;
        viewer.finish()?;
        info!("sent the Rerun recording");
    }
"""),
    ])
