"""Copy a bctoolkit recording with every array gzip-compressed (lossless), leaving out the
probes' optional camera poses X_WC (T, 4, 4): how the fixtures here were made.

    python tests/data/repack_recording.py SRC.h5 DST.h5
"""

import sys

import h5py


def repack(src: str, dst: str) -> None:
    with h5py.File(src, "r") as f, h5py.File(dst, "w") as g:
        for k, v in f.attrs.items():
            g.attrs[k] = v

        def copy(name, obj):
            if isinstance(obj, h5py.Group):
                h = g.require_group(name)
                for k, v in obj.attrs.items():
                    h.attrs[k] = v
                return
            if name.endswith("X_WC") and obj.ndim == 3:
                return  # a probe's camera poses (optional in the schema)
            kw = {}
            if obj.size > 16:
                kw = {"compression": "gzip", "compression_opts": 9,
                      "shuffle": not name.endswith("depth")}
            d = g.create_dataset(name, data=obj[()], **kw)
            for k, v in obj.attrs.items():
                d.attrs[k] = v

        f.visititems(copy)


if __name__ == "__main__":
    repack(sys.argv[1], sys.argv[2])
