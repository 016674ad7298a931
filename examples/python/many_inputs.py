"""Every core on a folder of image pairs and clips, through Dask's distributed scheduler.

    python3 examples/python/many_inputs.py FOLDER OUT.jsonl [--workers N] [--scheduler ADDRESS]
                                           [--sequential]

FOLDER holds the inputs, one entry each, in name order:
- a pair: a folder with a.* and b.* (any image format OpenCV reads) and K.txt (3x3);
- a clip: a video file (.mp4, .avi, .mkv, .mov) or a folder of frames, with the intrinsics of
  its full-size frames in CLIP.K.txt beside it (for a video) or K.txt inside it (for frames).

OUT.jsonl gets one line per pair and one per frame, ordered by input and frame, with the fields
of docs/json.md that do not depend on timing. The records are the same whether the inputs run one
after another in this process (--sequential), on a local cluster of N worker processes (the
default: one per core), or on a cluster started elsewhere (--scheduler tcp://host:8786, e.g.
`dask-scheduler` and `dask-worker` on each machine, with mvfilter importable there). One input is
one task: a clip's frames depend on each other through the sequence's reference window and warm
start, so a clip runs on one worker, and many clips and pairs fill many workers. Each worker runs
one task at a time with one thread, so that OpenCV's own threads do not compete with the others.
"""
import argparse
import json
import os
import sys

import cv2
import numpy as np

import mvfilter

VIDEO_EXTENSIONS = (".mp4", ".avi", ".mkv", ".mov")
IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm", ".pgm")


def image_in(folder, stem):
    for name in sorted(os.listdir(folder)):
        root, ext = os.path.splitext(name)
        if root == stem and ext.lower() in IMAGE_EXTENSIONS:
            return os.path.join(folder, name)
    return None


def inputs_of(folder):
    """[(kind, name, path)] in name order; kind is 'pair' or 'clip'."""
    found = []
    for name in sorted(os.listdir(folder)):
        path = os.path.join(folder, name)
        if os.path.isdir(path):
            if image_in(path, "a") and image_in(path, "b") and os.path.exists(
                    os.path.join(path, "K.txt")):
                found.append(("pair", name, path))
            elif os.path.exists(os.path.join(path, "K.txt")):
                found.append(("clip", name, path))
        elif name.lower().endswith(VIDEO_EXTENSIONS):
            found.append(("clip", name, path))
    return found


def selection_record(s):
    c = s.counts
    return {"status": str(s.status), "calibration": str(s.calibration), "N": int(c.matches),
            "kept": int(c.kept),
            "rejected": {"epipolar": int(c.rejected_epipolar),
                         "motion_vector": int(c.rejected_motion_vector),
                         "coherent_motion": int(c.rejected_coherent),
                         "depth": int(c.rejected_depth),
                         "undetermined": int(c.undetermined)},
            "R": s.R.ravel().tolist(), "t": s.t.tolist(), "sigma_px": float(s.sigma_px),
            "gate_px": float(s.epsilon_px), "lambda": float(s.lambda_),
            "verdict": s.verdicts.tolist()}


def run_pair(name, path):
    a = cv2.imread(image_in(path, "a"))
    b = cv2.imread(image_in(path, "b"))
    if a is None or b is None:
        raise ValueError(f"{path}: an image cannot be read")
    K = np.loadtxt(os.path.join(path, "K.txt"))
    m = mvfilter.match_orb(a, b)
    s = mvfilter.select(m.x_a, m.x_b, K, distances=m.distances, noise_scales=m.noise_scales)
    record = {"input": name, "kind": "pair"}
    record.update(selection_record(s))
    return [record]


def frames_of(path):
    if os.path.isdir(path):
        for name in sorted(os.listdir(path)):
            if os.path.splitext(name)[1].lower() in IMAGE_EXTENSIONS:
                frame = cv2.imread(os.path.join(path, name))
                if frame is None:
                    raise ValueError(f"{path}/{name}: cannot be decoded")
                yield frame
        return
    video = cv2.VideoCapture(path)
    if not video.isOpened():
        raise ValueError(f"{path}: cannot open the video")
    while True:
        ok, frame = video.read()
        if not ok:
            return
        yield frame


def run_clip(name, path):
    k_path = os.path.join(path, "K.txt") if os.path.isdir(path) else path + ".K.txt"
    sequence = mvfilter.Sequence(np.loadtxt(k_path))
    records = []
    for frame in frames_of(path):
        r = sequence.add(frame)
        record = {"input": name, "kind": "frame", "frame": r.frame, "reference": r.reference,
                  "keypoints": r.num_keypoints}
        if r.reference is not None:
            record.update(selection_record(r.selection))
        records.append(record)
    return records


def run_input(kind, name, path):
    """The records of one input: a pair's one, or a clip's one per frame."""
    cv2.setNumThreads(1)  # one core per task: the workers share the machine
    return run_pair(name, path) if kind == "pair" else run_clip(name, path)


def run_sequential(found):
    return [record for kind, name, path in found for record in run_input(kind, name, path)]


def run_distributed(found, client):
    futures = client.map(run_input, *zip(*found), pure=False) if found else []
    return [record for records in client.gather(futures) for record in records]


def local_client(workers):
    from dask.distributed import Client, LocalCluster
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None, host="127.0.0.1")
    return Client(cluster)


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("folder")
    parser.add_argument("out")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--scheduler", help="the address of a running Dask scheduler")
    parser.add_argument("--sequential", action="store_true",
                        help="run every input in this process, one after another")
    args = parser.parse_args(argv[1:])
    if not os.path.isdir(args.folder):
        print(f"many_inputs.py: {args.folder}: no such folder", file=sys.stderr)
        return 2
    if args.workers < 1:
        print("many_inputs.py: --workers must be >= 1", file=sys.stderr)
        return 2
    found = inputs_of(args.folder)
    if not found:
        print(f"many_inputs.py: {args.folder}: no pair folder and no clip", file=sys.stderr)
        return 2
    if args.sequential:
        records = run_sequential(found)
    else:
        from dask.distributed import Client
        client = Client(args.scheduler) if args.scheduler else local_client(args.workers)
        with client:
            records = run_distributed(found, client)
    with open(args.out, "w") as out:
        for record in records:
            out.write(json.dumps(record) + "\n")
    pairs = sum(kind == "pair" for kind, _, _ in found)
    print(f"{pairs} pairs, {len(found) - pairs} clips, {len(records)} records -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
