"""What gets through no more (diagnostics side): a train split of one class warns in
one line; weights that are a planted pickle, or of another shape, are refused in one
line naming the file (and the tensor); a permuted classes_ is refused; report of a
pipe says so."""
import os
import pickle

import numpy as np
import pytest
import torch
from torch import nn

from diagnostics.cli import main
from diagnostics.errors import DiagnosticsWarning, MethodError
from diagnostics.methods.features import _check_classes
from diagnostics.models import linemap_net
from diagnostics.models.weights import load_weights, state_dict_problem


class Planted:
    def __reduce__(self):
        return (os.system, ("echo planted",))


def test_a_planted_pickle_is_refused_without_torch_warnings(tmp_path, recwarn):
    path = tmp_path / "weights.pt"
    path.write_bytes(pickle.dumps(Planted()))
    with pytest.raises(pickle.UnpicklingError):
        load_weights(path)
    assert len(recwarn) == 0


def test_weights_of_another_shape_name_the_tensor():
    small, large = nn.Sequential(nn.Linear(3, 4)), nn.Sequential(nn.Linear(3, 5))
    with pytest.raises(RuntimeError) as caught:
        small.load_state_dict(large.state_dict())
    problem = state_dict_problem(caught.value)
    assert problem.startswith("size mismatch for 0.weight") and problem.endswith("; 1 more")
    assert "\n" not in problem


def test_a_line_map_network_of_other_weights_is_refused_naming_the_tensor(tmp_path):
    config = linemap_net.LineMapNetConfig()
    model = linemap_net.LineMapNet(config)
    linemap_net.save(tmp_path, model, config)
    state = torch.load(tmp_path / linemap_net.WEIGHTS_FILE, weights_only=True)
    name = next(iter(state))
    state[name] = torch.zeros(1)
    torch.save(state, tmp_path / linemap_net.WEIGHTS_FILE)
    with pytest.raises(linemap_net.LineMapError, match=f"size mismatch for {name}"):
        linemap_net.load(tmp_path)


def test_a_permuted_classes_is_refused(tmp_path):
    _check_classes(tmp_path, np.array([0, 1, 2, 3]))
    with pytest.raises(MethodError, match="ascending"):
        _check_classes(tmp_path, np.array([1, 0, 2, 3]))


def test_report_of_a_pipe_says_so_in_one_line(tmp_path, capsys):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    assert main(["report", str(fifo), "--out", str(tmp_path / "r.html")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "neither a folder nor a file" in err


def test_a_train_split_of_one_class_warns(quick):
    from datagen.dataset import open_dataset
    from diagnostics.methods import make_method
    from diagnostics.representations.windows import load_windows
    method = make_method("features-rf")
    X, y, meta = load_windows(quick, "train", method.choose_window(open_dataset(quick)))
    keep = np.flatnonzero(y == 0)
    with pytest.warns(DiagnosticsWarning, match="one class only") as caught:
        method.fit(np.asarray(X)[keep], y[keep], meta.iloc[keep].reset_index(drop=True))
    assert len(caught) == 1 and "\n" not in str(caught[0].message)
