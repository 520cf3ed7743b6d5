"""`sonardesk labels export|import`: training sets in COCO and the ARACATI CSV layout, and back."""

from __future__ import annotations

from sonardesk.core.session import Session

from .cli import print_json
from .progress import TextProgress


def register(sub) -> None:
    p = sub.add_parser("labels", help="export labelled segments as a training set (COCO, ARACATI CSV) or import one")
    ss = p.add_subparsers(dest="labels_cmd", metavar="SUBCOMMAND", required=True)
    e = ss.add_parser("export", help="write the session's labelled segments and frames")
    e.add_argument("session")
    e.add_argument("--format", choices=["coco", "csv"], default="coco")
    e.add_argument("--out", required=True, help="folder to write")
    e.add_argument("--prefix", default="SonarDesk", help="csv: file name prefix (PREFIX_gd.csv, PREFIX_svm.csv, ...)")
    e.add_argument("--all-labels", action="store_true",
                   help="also unconfirmed labels (propagated, suggested); default: training data only")
    e.set_defaults(func=run_export)
    i = ss.add_parser("import", help="read labels from a COCO export or ARACATI-layout CSVs into a session")
    i.add_argument("session")
    i.add_argument("source", help="annotations.json, its folder, or a folder of PREFIX_gd/_svm.csv")
    i.add_argument("--format", choices=["coco", "csv"])
    i.add_argument("--prefix")
    i.set_defaults(func=run_import)


def run_export(args) -> int:
    from sonardesk.core.io.training_sets import export_aracati_csv, export_coco
    with Session.open(args.session) as s:
        if args.format == "coco":
            r = export_coco(s, args.out, args.all_labels, progress=TextProgress("export"))
        else:
            r = export_aracati_csv(s, args.out, args.prefix, args.all_labels)
    print_json(r)
    return 0


def run_import(args) -> int:
    from sonardesk.core.io.training_import import import_training_set
    with Session.open(args.session) as s:
        print_json(import_training_set(s, args.source, args.format, args.prefix))
    return 0
