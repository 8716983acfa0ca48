"""config/*.yaml and the README node tables are generated from the parameter dataclasses."""

from dataclasses import fields

import pytest
import yaml

from croprow_ros1.nodes import paramdoc
from croprow_ros1.params import iter_specs


def test_config_files_and_doc_tables_match_the_dataclasses():
    drift = [str(path) for path, text in paramdoc.targets().items() if path.read_text() != text]
    assert not drift, ('regenerate with `python -m croprow_ros1.nodes.paramdoc --write`: '
                       f'{drift}')


@pytest.mark.parametrize('node', sorted(paramdoc.NODES))
def test_yaml_loads_to_the_defaults_and_names_every_parameter(node):
    cls, _ = paramdoc.NODES[node]
    values = yaml.safe_load(paramdoc.yaml_text(node))
    assert list(values) == [f.name for f in fields(cls)]
    assert cls.from_dict(values) == cls()


@pytest.mark.parametrize('node', sorted(paramdoc.NODES))
def test_every_readme_row_has_type_default_and_meaning(node):
    cls, _ = paramdoc.NODES[node]
    rows = paramdoc.table_text(node).splitlines()[2:]
    assert len(rows) == len(fields(cls))
    for row, (name, _kind, _default, spec) in zip(rows, iter_specs(cls)):
        cells = [c.strip() for c in row.strip('|').split(' | ')]
        assert cells[0] == f'`~{name}`' and cells[1] in ('bool', 'int', 'double', 'string')
        assert cells[2] and cells[5].startswith(spec.doc.replace('|', '\\|'))


def test_readme_has_a_table_per_node():
    readme = (paramdoc.ROOT / 'README.md').read_text()
    for node in paramdoc.NODES:
        assert f'<!-- params:{node} -->' in readme


def test_check_reports_drift_and_write_repairs_it(tmp_path, capsys):
    for path in paramdoc.targets():
        rel = path.relative_to(paramdoc.ROOT)
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(path.read_text())
    assert paramdoc.main(['--check'], root=tmp_path) == 0
    cfg = tmp_path / 'config' / 'controller.yaml'
    cfg.write_text(cfg.read_text().replace('\nv: 0.5\n', '\nv: 0.7\n'))
    assert paramdoc.main(['--check'], root=tmp_path) == 1
    assert 'differs: config/controller.yaml' in capsys.readouterr().out
    assert paramdoc.main(['--write'], root=tmp_path) == 0
    assert paramdoc.main(['--check'], root=tmp_path) == 0
    assert '\nv: 0.5\n' in cfg.read_text()
