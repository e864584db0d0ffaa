"""The one hashing module: SHA-256 of exactly what is fed, one canonical JSON, keys as the fingerprints' first
KEY_CHARS characters; and the cache folders and file names it names keep the values the reference records hold."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import torch

from benchbench.core.hashing import KEY_CHARS, Digest, canonical_json, file_fingerprint, fingerprint_of, key_of
from benchbench.data.synthetic.sequence_gen import sequences_root
from benchbench.data.synthetic.sequences import SequencesSpec
from benchbench.data.synthetic.stills import StillsSpec
from benchbench.data.synthetic.swing import swing_folder
from benchbench.deploy.export import network_hash, source_files


def test_a_digest_is_the_sha256_of_its_parts_in_order() -> None:
    assert Digest("ab", b"c").hex() == hashlib.sha256(b"abc").hexdigest()
    assert Digest().add("a").add(b"bc").hex() == Digest("abc").hex()
    assert Digest("ab").hex() != Digest("ba").hex()
    assert Digest("abc").key() == hashlib.sha256(b"abc").hexdigest()[:KEY_CHARS]
    assert len(Digest().hex()) == 64 and KEY_CHARS == 16


def test_an_array_is_told_apart_by_its_dtype_and_shape() -> None:
    array = np.arange(12, dtype=np.int32).reshape(3, 4)
    same = Digest().add_array(array.copy()).hex()
    assert Digest().add_array(array).hex() == same
    # a transposed view holds the same values in another order: its C-ordered bytes differ
    assert Digest().add_array(array.T).hex() == Digest().add_array(np.ascontiguousarray(array.T)).hex()
    others = {Digest().add_array(a).hex() for a in (array.reshape(4, 3), array.astype(np.int64), array.T)}
    assert same not in others and len(others) == 3


def test_a_file_fingerprint_is_the_sha256_of_its_bytes(tmp_path: Path) -> None:
    path = tmp_path / "blob.bin"
    data = np.random.default_rng(0).bytes(3 << 20)  # more than one read chunk
    path.write_bytes(data)
    assert file_fingerprint(path) == hashlib.sha256(data).hexdigest() == Digest().add_file(path).hex()


def test_canonical_json_sorts_keys_and_drops_spaces() -> None:
    value = {"b": [1, 2.5], "a": {"d": None, "c": Path("x")}}
    assert canonical_json(value) == '{"a":{"c":"x","d":null},"b":[1,2.5]}'
    assert canonical_json(value) == canonical_json(dict(reversed(list(value.items()))))
    assert fingerprint_of(value) == Digest(canonical_json(value)).hex()
    assert key_of(value) == fingerprint_of(value)[:KEY_CHARS]


def test_cache_folders_keep_the_names_the_reference_records_hold() -> None:
    # results/records name these folders in their dataset fingerprints
    assert StillsSpec().folder("/cache").name == "stills-7458516eb5332a56"
    assert swing_folder(StillsSpec(), "test", 7, "/cache").name == "swing-17b3f78df959663a"
    assert sequences_root(SequencesSpec(), "/cache").name == "sequences-7cd2fc7d168d1cc7"


def test_network_hash_keeps_the_names_of_cached_exports() -> None:
    torch.manual_seed(0)
    network = torch.nn.Sequential(torch.nn.Conv2d(3, 4, 3), torch.nn.ReLU())
    first = network_hash(network)
    # the value cached ONNX files are named by: class, structure, torch version, module code, then each tensor
    expected = hashlib.sha256(f"torch.nn.modules.container.Sequential\n{network!r}\ntorch {torch.__version__}\n".encode())
    for path in source_files(network):
        expected.update(path.read_bytes())
    for name, tensor in network.state_dict().items():
        expected.update(f"{name}:{tensor.dtype}:{tuple(tensor.shape)}\n".encode() + tensor.numpy().tobytes())
    assert first == expected.hexdigest()
    with torch.no_grad():
        network[0].bias[0] += 1.0
    assert network_hash(network) != first
