//! The editor's part of the live page: the scribble editor (outside the page's refreshed
//! root, so a refresh never loses a stroke), its configuration as JSON inside the root (read
//! again after every refresh: new overlays, regions, sizes) and the parameter controls in
//! each node's table. Everything it writes goes through the token-checked POST endpoints of
//! [`crate::serve`].

use std::fmt::Write as _;

use serde_json::{json, Value as Json};
use stylfab_nodes::api::{ParamSpec, ParamType, ParamValue, PartsEdit};

use super::{control_value, editable_type, overlays, Targets, MAX_OVERLAYS};
use crate::exec::RunResult;
use crate::graph::Graph;
use crate::page::esc;

/// The page file (with its version) that shows output `port` of node `i`, when it has one.
fn output_src(graph: &Graph, result: &RunResult, i: usize, port: &str) -> Option<String> {
    let node = &graph.nodes[i];
    let value = result.values.get(i)?.as_ref()?.get(port)?;
    let hash = result.nodes[i].outputs.get(port)?;
    let is_default = node.kind.outputs.first().is_some_and(|o| o.name == port);
    let name = crate::export::file_name(&node.name, port, is_default, value);
    Some(crate::page::src(&name, hash, true))
}

/// The editor's configuration: every painted file with its photo and overlays.
pub fn config(graph: &Graph, result: &RunResult, targets: &Targets) -> Json {
    let mut paints = Vec::new();
    for t in &targets.paints {
        let Some(i) = graph.index(&t.node) else { continue };
        let node = &graph.nodes[i];
        let over = node.kind.param(&t.param).and_then(|s| match s.ty {
            ParamType::Painting { over, .. } => Some(over),
            _ => None,
        });
        let photo = over
            .and_then(|o| node.inputs.iter().find(|w| w.port == o))
            .and_then(|w| output_src(graph, result, w.node, w.output));
        let layers: Vec<Json> = overlays(graph, result, i, MAX_OVERLAYS)
            .into_iter()
            .filter_map(|(j, port)| {
                let src = output_src(graph, result, j, port)?;
                Some(json!({"name": format!("{}.{port}", graph.nodes[j].name), "src": src}))
            })
            .collect();
        let mut v = serde_json::to_value(t).expect("targets serialize");
        v["photo_src"] = json!(photo);
        v["overlays"] = json!(layers);
        v["hash"] = json!(node
            .files
            .iter()
            .find(|f| f.param == t.param)
            .map(|f| f.hash.clone()));
        paints.push(v);
    }
    json!({"paints": paints, "turns": turns(graph, result), "parts": parts_config(targets)})
}

/// The parameters the page turns by dragging across an image ([`ParamType::Turn`]): the
/// node, the image's port, the range, and the value now (set, else the node's choice).
fn turns(graph: &Graph, result: &RunResult) -> Vec<Json> {
    let mut out = Vec::new();
    for (i, node) in graph.nodes.iter().enumerate() {
        for spec in node.kind.params {
            let ParamType::Turn {
                min,
                max,
                view,
                per_width,
                chosen: (port, pointer),
            } = spec.ty
            else {
                continue;
            };
            let value = match node.params.get(spec.name) {
                Some(v) => control_value(v).as_f64(),
                None => result.values.get(i).and_then(|v| v.as_ref()).and_then(|v| {
                    match v.get(port).map(|v| &**v) {
                        Some(stylfab_nodes::api::Value::Data(d)) => d.pointer(pointer)?.as_f64(),
                        _ => None,
                    }
                }),
            };
            out.push(json!({
                "node": node.name, "param": spec.name, "view": view, "min": min, "max": max,
                "per_width": per_width, "value": value, "set": node.params.get(spec.name).is_some(),
                "unit": spec.unit,
            }));
        }
    }
    out
}

/// The part lists the page edits by clicking a part, each with its picker.
fn parts_config(targets: &Targets) -> Json {
    let mut pickers: Vec<Json> = Vec::new();
    let mut lists = Vec::new();
    for t in &targets.parts {
        let id = format!("{}.{}", t.picker.node, t.picker.port);
        if !pickers.iter().any(|p| p["id"] == json!(id)) {
            let mut p = serde_json::to_value(&*t.picker).expect("pickers serialize");
            p["id"] = json!(id);
            pickers.push(p);
        }
        let (kind, action) = match t.edit {
            PartsEdit::Order => ("order", String::new()),
            PartsEdit::Set { action } => ("set", action.to_string()),
        };
        lists.push(json!({
            "node": t.node, "param": t.param, "edit": kind, "action": action,
            "current": t.current, "picker": id,
        }));
    }
    json!({"pickers": pickers, "lists": lists})
}

/// The editor's shell (outside the refreshed root, hidden while there is nothing to paint)
/// and its configuration (inside the root, read again after each refresh).
pub fn shell(run: Option<(&Graph, &RunResult)>, targets: &Targets) -> (String, String) {
    let cfg = match run {
        Some((graph, result)) => config(graph, result, targets),
        None => json!({"paints": [], "turns": [], "parts": {"pickers": [], "lists": []}}),
    };
    let shown = cfg["paints"].as_array().is_some_and(|p| !p.is_empty());
    let cfg = cfg.to_string();
    // inside a script element: no "</" may end it early
    let cfg = cfg.replace("</", "<\\/");
    let config = format!("<script type=\"application/json\" id=\"edit-config\">{cfg}</script>\n");
    let shell = if shown {
        EDITOR_HTML.to_string()
    } else {
        EDITOR_HTML.replacen("<section id=\"editor\"", "<section id=\"editor\" hidden", 1)
    };
    (shell, config)
}

/// A parameter's control for the node's table, or `None` when the page does not edit it.
pub fn control(node: &str, spec: &ParamSpec, value: Option<&ParamValue>, explicit: bool) -> Option<String> {
    if !editable_type(&spec.ty) {
        return None;
    }
    let data = format!("data-node=\"{}\" data-param=\"{}\"", esc(node), esc(spec.name));
    // an unset automatic parameter: an empty field
    let current = value.map_or(Json::Null, control_value);
    let shown = |v: &Json| if v.is_null() { String::new() } else { v.to_string() };
    let mut s = String::new();
    match spec.ty {
        ParamType::Bool => {
            let checked = if current == json!(true) { " checked" } else { "" };
            let _ = write!(
                s,
                "<input type=\"checkbox\" class=\"pe\" data-type=\"bool\" {data}{checked}>"
            );
        }
        ParamType::Choice(options) => {
            let _ = write!(s, "<select class=\"pe\" data-type=\"choice\" {data}>");
            for o in options {
                let sel = if current == json!(o) { " selected" } else { "" };
                let _ = write!(s, "<option{sel}>{}</option>", esc(o));
            }
            s.push_str("</select>");
        }
        ParamType::Int { min, max } => {
            let _ = write!(
                s,
                "<input type=\"number\" class=\"pe\" data-type=\"int\" {data} step=\"1\"{}{} value=\"{}\" placeholder=\"auto\">",
                if min > i64::MIN { format!(" min=\"{min}\"") } else { String::new() },
                if max < i64::MAX { format!(" max=\"{max}\"") } else { String::new() },
                shown(&current),
            );
        }
        ParamType::Float { min, max } | ParamType::Length { min, max } | ParamType::Turn { min, max, .. } => {
            let bound = |name: &str, v: f64| {
                if v.is_finite() {
                    format!(" {name}=\"{v}\"")
                } else {
                    String::new()
                }
            };
            let kind = if matches!(spec.ty, ParamType::Float { .. } | ParamType::Turn { .. }) {
                "float"
            } else {
                "length"
            };
            match current.as_str() {
                // a length written in px: edited as text ("3 px")
                Some(text) => {
                    let _ = write!(
                        s,
                        "<input type=\"text\" class=\"pe\" data-type=\"text\" {data} size=\"8\" value=\"{}\">",
                        esc(text)
                    );
                }
                None => {
                    let _ = write!(
                        s,
                        "<input type=\"number\" class=\"pe\" data-type=\"{kind}\" {data} step=\"any\"{}{} value=\"{}\" placeholder=\"auto\">",
                        bound("min", min),
                        bound("max", max),
                        shown(&current)
                    );
                }
            }
        }
        _ => return None,
    }
    if explicit {
        let _ = write!(
            s,
            " <button type=\"button\" class=\"pe-reset\" {data} title=\"reset to the kind's default\">reset</button>"
        );
    }
    Some(s)
}

pub const STYLE: &str = "
#editor{max-width:1200px;margin:0 auto;padding:8px 20px;background:#fff;border-bottom:1px solid #ddd}
#editor .bar{display:flex;flex-wrap:wrap;gap:8px;align-items:center;margin:4px 0}
#editor .regions label{display:inline-flex;align-items:center;gap:3px;padding:1px 5px;border:1px solid #ccc;border-radius:4px;cursor:pointer}
#editor .regions input:checked+span.chip{outline:2px solid #1d4f91}
#editor .stage{position:relative;display:inline-block;border:1px solid #aaa;background:#fff;touch-action:none;user-select:none}
#editor .stage img,#editor .stage canvas{position:absolute;left:0;top:0;width:100%;height:100%;image-rendering:pixelated}
#editor .stage img.photo{position:static;display:block}
#editor .stage img.overlay{opacity:.45}
#editor canvas.paint{cursor:crosshair}
.edit-status{font-size:13px;color:#555;min-height:1.2em}
.edit-status.error{color:#a02015;font-weight:600}
input.pe[type=number]{width:7em}button.pe-reset{font-size:11px;padding:0 4px}
figure.turn img.map{cursor:ew-resize;touch-action:none}figure.pick img.map{cursor:pointer}
figure.turn,figure.pick{position:relative}
.turn-label{position:absolute;left:8px;top:8px;background:#1d4f91;color:#fff;padding:2px 6px;border-radius:4px;font-size:13px;pointer-events:none}
#part-menu{position:fixed;z-index:20;background:#fff;border:1px solid #888;border-radius:4px;padding:6px;box-shadow:0 2px 8px rgba(0,0,0,.25);font-size:13px}
#part-menu button{display:block;width:100%;margin:2px 0;text-align:left}
";

const EDITOR_HTML: &str = "<section id=\"editor\" data-state=\"loading\">
<h2>Scribbles <select id=\"edit-target\"></select> <span id=\"edit-file\" class=\"unit\"></span></h2>
<div class=\"bar regions\" id=\"edit-regions\"></div>
<div class=\"bar\">
<label><input type=\"radio\" name=\"edit-tool\" value=\"paint\" checked> paint</label>
<label><input type=\"radio\" name=\"edit-tool\" value=\"erase\"> erase</label>
<label><input type=\"radio\" name=\"edit-tool\" value=\"fill\"> fill</label>
<label>brush <input type=\"number\" id=\"edit-brush\" value=\"2\" min=\"0.1\" step=\"0.1\" style=\"width:5em\"> mm</label>
<button type=\"button\" id=\"edit-undo\">undo</button><button type=\"button\" id=\"edit-redo\">redo</button>
<button type=\"button\" id=\"edit-save\">save</button>
<label>zoom <select id=\"edit-zoom\"><option value=\"fit\">fit</option><option value=\"1\">100%</option><option value=\"2\">200%</option></select></label>
<span id=\"edit-overlays\"></span>
</div>
<div class=\"bar\">new region <input id=\"edit-region-name\" placeholder=\"name\" size=\"10\"> <input type=\"color\" id=\"edit-region-color\" value=\"#3070c0\"> <button type=\"button\" id=\"edit-region-add\">add</button></div>
<div class=\"stage\" id=\"edit-stage\"><img class=\"photo\" id=\"edit-photo\" alt=\"the photo\"><canvas class=\"paint\" id=\"edit-canvas\"></canvas></div>
<div id=\"edit-status\" class=\"edit-status\"></div>
</section>
";

/// The editor's behaviour. A stroke stamps discs of the brush's radius (in the file's
/// pixels: `mm * px_per_mm / 2`) at every pixel step of the pointer's path into a label
/// array, so the file gets exact region colours, never a blend.
pub const SCRIPT: &str = r#"
(function(){
  var token=null,tab=Math.random().toString(36).slice(2,12);
  var m=/[#&]token=([0-9a-fA-F]+)/.exec(location.hash);
  try{
    if(m){token=m[1];sessionStorage.setItem('stylfab-token',token);history.replaceState(null,'',location.pathname+location.search);}
    else token=sessionStorage.getItem('stylfab-token');
  }catch(e){if(m)token=m[1];}
  var E={t:null,w:0,h:0,lab:null,pal:[],cur:1,undo:[],redo:[],dirty:false,saving:false,again:false,timer:null,show:{},loaded:null};
  window.stylfabEditor=E;
  function $(id){return document.getElementById(id);}
  function status(text,error){var s=$('edit-status');if(!s)return;s.textContent=text;s.className='edit-status'+(error?' error':'');}
  function state(s){var ed=$('editor');if(ed)ed.dataset.state=s;}
  function post(path,body,type){
    return fetch(path,{method:'POST',headers:{'X-Stylfab-Token':token||'','X-Stylfab-Tab':tab,'Content-Type':type},body:body})
      .then(function(r){return r.json().catch(function(){return {ok:false,error:r.status+' '+r.statusText};});})
      .catch(function(e){return {ok:false,error:String(e)};});
  }
  function config(){var c=$('edit-config');return c?JSON.parse(c.textContent):{paints:[]};}
  function rgb(h){return [parseInt(h.substr(1,2),16),parseInt(h.substr(3,2),16),parseInt(h.substr(5,2),16)];}
  function palette(t){
    var p=[{name:'paper',hex:t.blank}];
    Object.keys(t.regions).sort().forEach(function(n){p.push({name:n,hex:t.regions[n]});});
    t.extra.forEach(function(h){p.push({name:h,hex:h});});
    p.forEach(function(e){e.rgb=rgb(e.hex);});
    return p;
  }
  function draw(){
    var c=$('edit-canvas');if(!c||!E.lab)return;
    var ctx=c.getContext('2d'),img=ctx.createImageData(E.w,E.h),d=img.data;
    for(var i=0;i<E.lab.length;i++){var l=E.lab[i];if(l){var q=E.pal[l].rgb;d[4*i]=q[0];d[4*i+1]=q[1];d[4*i+2]=q[2];d[4*i+3]=255;}}
    ctx.putImageData(img,0,0);
  }
  function zoom(){
    var st=$('edit-stage'),z=$('edit-zoom').value,ph=$('edit-photo');if(!st)return;
    var w=z==='fit'?Math.min(E.w,Math.max(200,st.parentNode.clientWidth-4)):E.w*(+z);
    ph.style.width=w+'px';ph.style.height=(w*E.h/E.w)+'px';
  }
  function regions(){
    var box=$('edit-regions');box.innerHTML='';
    E.pal.forEach(function(p,i){
      if(!i)return;
      var l=document.createElement('label');
      l.innerHTML='<input type="radio" name="edit-region"><span class="chip"></span><span></span>';
      l.querySelector('input').value=i;l.querySelector('input').checked=i===E.cur;
      l.querySelector('.chip').style.background=p.hex;l.lastChild.textContent=p.name;l.dataset.region=p.name;
      l.querySelector('input').onchange=function(){E.cur=i;};
      box.appendChild(l);
    });
  }
  function layers(t){
    var box=$('edit-overlays'),st=$('edit-stage');
    st.querySelectorAll('img.overlay').forEach(function(i){i.remove();});
    box.innerHTML='';
    t.overlays.forEach(function(o){
      var img=document.createElement('img');img.className='overlay';img.src=o.src;img.alt=o.name;img.dataset.overlay=o.name;
      img.hidden=!E.show[o.name];st.insertBefore(img,$('edit-canvas'));
      var l=document.createElement('label'),cb=document.createElement('input');cb.type='checkbox';cb.checked=!!E.show[o.name];cb.dataset.overlay=o.name;
      cb.onchange=function(){E.show[o.name]=cb.checked;img.hidden=!cb.checked;};
      l.appendChild(cb);l.appendChild(document.createTextNode(' '+o.name));box.appendChild(l);
    });
  }
  function load(t,told){
    E.t=t;E.w=t.width;E.h=t.height;
    $('edit-file').textContent=t.file+' · '+t.width+'×'+t.height+' px · '+t.px_per_mm.toFixed(2)+' px/mm'+(t.refused?' · read only: '+t.refused:'');
    var c=$('edit-canvas');c.width=E.w;c.height=E.h;
    $('edit-photo').src=t.photo_src||'';
    E.pal=palette(t);if(E.cur>=E.pal.length)E.cur=1;regions();layers(t);zoom();
    E.lab=new Uint8Array(E.w*E.h);
    if(!token){status('read only: open the address with #token=… that stylfab watch printed to edit');state('ready');draw();return;}
    state('loading');
    fetch('/edit/file?target='+encodeURIComponent(t.id),{headers:{'X-Stylfab-Token':token},cache:'no-store'})
      .then(function(r){if(!r.ok)throw new Error('cannot load '+t.file+': '+r.status);return r.blob();})
      .then(function(b){return createImageBitmap(b,{colorSpaceConversion:'none',premultiplyAlpha:'none'});})
      .then(function(bm){
        var o=document.createElement('canvas');o.width=E.w;o.height=E.h;var x=o.getContext('2d');x.drawImage(bm,0,0);
        var d=x.getImageData(0,0,E.w,E.h).data,idx={};
        E.pal.forEach(function(p,i){idx[p.rgb.join(',')]=i;});
        for(var i=0;i<E.lab.length;i++){E.lab[i]=d[4*i+3]<128?0:(idx[d[4*i]+','+d[4*i+1]+','+d[4*i+2]]||0);}
        E.loaded=t.hash;E.dirty=false;E.undo=[];E.redo=[];draw();state('ready');status(told||'');
      }).catch(function(e){status(e.message,true);state('error');});
  }
  function remap(t){
    var old=E.pal,np=palette(t),idx={};np.forEach(function(p,i){idx[p.hex]=i;});
    var map=old.map(function(p){return idx[p.hex]||0;});
    for(var i=0;i<E.lab.length;i++)E.lab[i]=map[E.lab[i]];
    E.cur=map[E.cur]||1;E.pal=np;E.t=t;regions();
  }
  function refreshed(){
    var c=config(),t=null;
    c.paints.forEach(function(p){if(E.t&&p.id===E.t.id)t=p;});
    var sel=$('edit-target');if(!sel)return;
    $('editor').hidden=!c.paints.length;
    var ids=c.paints.map(function(p){return p.id;}).join();
    if(sel.dataset.ids!==ids){sel.innerHTML='';c.paints.forEach(function(p){var o=document.createElement('option');o.textContent=p.id;sel.appendChild(o);});sel.dataset.ids=ids;sel.hidden=c.paints.length<2;}
    if(!t){if(c.paints.length)load(c.paints[0]);return;}
    if(t.width!==E.w||t.height!==E.h){load(t);return;}
    remap(t);$('edit-photo').src=t.photo_src||'';layers(t);
    $('edit-file').textContent=t.file+' · '+t.width+'×'+t.height+' px · '+t.px_per_mm.toFixed(2)+' px/mm'+(t.refused?' · read only: '+t.refused:'');
  }
  function at(e){
    var r=$('edit-canvas').getBoundingClientRect();
    return [Math.floor((e.clientX-r.left)*E.w/r.width),Math.floor((e.clientY-r.top)*E.h/r.height)];
  }
  function stamp(x,y,v){
    var r=Math.max(0.5,(+$('edit-brush').value||1)*E.t.px_per_mm/2),R=Math.ceil(r);
    for(var dy=-R;dy<=R;dy++){var yy=y+dy;if(yy<0||yy>=E.h)continue;
      for(var dx=-R;dx<=R;dx++){var xx=x+dx;if(xx<0||xx>=E.w||dx*dx+dy*dy>r*r)continue;E.lab[yy*E.w+xx]=v;}}
  }
  function line(a,b,v){
    var dx=b[0]-a[0],dy=b[1]-a[1],n=Math.max(Math.abs(dx),Math.abs(dy));
    for(var k=1;k<=n;k++)stamp(Math.round(a[0]+dx*k/n),Math.round(a[1]+dy*k/n),v);
  }
  function fill(p,v){
    var w=E.w,h=E.h,i0=p[1]*w+p[0],from=E.lab[i0];if(from===v)return;
    var stack=[i0];E.lab[i0]=v;
    while(stack.length){var i=stack.pop(),x=i%w,y=(i-x)/w;
      if(x>0&&E.lab[i-1]===from){E.lab[i-1]=v;stack.push(i-1);}
      if(x<w-1&&E.lab[i+1]===from){E.lab[i+1]=v;stack.push(i+1);}
      if(y>0&&E.lab[i-w]===from){E.lab[i-w]=v;stack.push(i-w);}
      if(y<h-1&&E.lab[i+w]===from){E.lab[i+w]=v;stack.push(i+w);}}
  }
  function tool(){var t=document.querySelector('input[name=edit-tool]:checked');return t?t.value:'paint';}
  // saved after a short pause (a new stroke within it waits for its own end)
  var PAUSE=150;
  function changed(){E.dirty=true;draw();clearTimeout(E.timer);E.timer=setTimeout(save,PAUSE);status('unsaved changes');}
  function save(){
    clearTimeout(E.timer);
    if(!E.t||!token||E.t.refused)return;
    if(E.saving){E.again=true;return;}
    E.saving=true;E.dirty=false;state('saving');if(E.times)E.times.save=performance.now();
    // raw RGB rows: the server checks and encodes them (a browser's PNG encoder takes a second)
    var d=new Uint8Array(E.w*E.h*3);
    for(var i=0;i<E.lab.length;i++){var q=E.pal[E.lab[i]].rgb;d[3*i]=q[0];d[3*i+1]=q[1];d[3*i+2]=q[2];}
    (function(){
      post('/edit/paint?target='+encodeURIComponent(E.t.id),d,'application/octet-stream').then(function(j){
        E.saving=false;if(E.times)E.times.answer=performance.now();
        if(j.ok){E.loaded=j.hash;state('saved');status('saved '+E.t.file);}else{E.dirty=true;state('error');status('not saved: '+j.error,true);}
        if(E.again){E.again=false;save();}
      });
    })();
  }
  function snapshot(){E.undo.push(E.lab.slice());if(E.undo.length>50)E.undo.shift();E.redo=[];}
  function undo(){if(!E.undo.length)return;E.redo.push(E.lab);E.lab=E.undo.pop();changed();}
  function redo(){if(!E.redo.length)return;E.undo.push(E.lab);E.lab=E.redo.pop();changed();}
  function setup(){
    var c=$('edit-canvas');if(!c)return;
    var last=null;
    c.addEventListener('pointerdown',function(e){
      if(!E.lab||!token||(E.t&&E.t.refused))return;
      e.preventDefault();clearTimeout(E.timer);var p=at(e),v=tool()==='erase'?0:E.cur;snapshot();
      if(tool()==='fill'){if(p[0]>=0&&p[1]>=0&&p[0]<E.w&&p[1]<E.h)fill(p,v);changed();return;}
      try{c.setPointerCapture(e.pointerId);}catch(_){}
      last=p;stamp(p[0],p[1],v);draw();
    });
    c.addEventListener('pointermove',function(e){if(!last)return;var p=at(e);line(last,p,tool()==='erase'?0:E.cur);last=p;draw();});
    function up(){if(!last)return;last=null;E.times={up:performance.now()};changed();}
    c.addEventListener('pointerup',up);c.addEventListener('pointercancel',up);
    $('edit-undo').onclick=undo;$('edit-redo').onclick=redo;$('edit-save').onclick=save;
    $('edit-zoom').onchange=zoom;window.addEventListener('resize',zoom);
    $('edit-target').onchange=function(){var id=this.value;config().paints.forEach(function(p){if(p.id===id)load(p);});};
    document.addEventListener('keydown',function(e){
      if(!(e.ctrlKey||e.metaKey)||e.target.tagName==='INPUT')return;
      if(e.key==='z'&&!e.shiftKey){e.preventDefault();undo();}else if(e.key==='y'||(e.key==='z'&&e.shiftKey)){e.preventDefault();redo();}
    });
    $('edit-region-add').onclick=function(){
      var n=$('edit-region-name').value.trim(),col=$('edit-region-color').value;
      post('/edit/region',JSON.stringify({target:E.t.id,name:n,color:col}),'application/json').then(function(j){
        status(j.ok?'region '+n+' added to the recipe':'not added: '+j.error,!j.ok);
      });
    };
  }
  // parameter controls, in every node's table (re-rendered with each page)
  function value(el){
    var t=el.dataset.type;
    if(t==='bool')return el.checked;
    if(t!=='choice'&&el.value.trim()==='')return null;
    if(t==='int')return parseInt(el.value,10);
    if(t==='float'||t==='length')return parseFloat(el.value);
    return el.value;
  }
  function param(node,name,v){
    if(!token){status('read only: open the address with #token=… to edit parameters',true);return;}
    status('setting '+node+'.'+name+' …');
    post('/edit/param',JSON.stringify({node:node,param:name,value:v}),'application/json').then(function(j){
      status(j.ok?(v===null?'reset ':'set ')+node+'.'+name+(v===null?'':' = '+j.value):'not set: '+j.error,!j.ok);
    });
  }
  document.addEventListener('change',function(e){
    var el=e.target;if(!el.classList||!el.classList.contains('pe'))return;
    var v=value(el);if(typeof v==='number'&&!isFinite(v)){status('not a number',true);return;}
    param(el.dataset.node,el.dataset.param,v);
  });
  document.addEventListener('click',function(e){
    var el=e.target;if(!el.classList||!el.classList.contains('pe-reset'))return;
    param(el.dataset.node,el.dataset.param,null);
  });
  // tactile controls: drag across an image to turn a parameter, click a part to order it
  function figImg(node,port){return document.querySelector('#node-'+CSS.escape(node)+' figure[data-port="'+CSS.escape(port)+'"] img.map');}
  function marks(){
    var c=config();
    (c.turns||[]).forEach(function(t){var i=figImg(t.node,t.view);if(i){i.parentNode.classList.add('turn');i.dataset.turn=t.node+'.'+t.param;i.title='drag sideways to turn '+t.node+'.'+t.param;}});
    var P=c.parts||{pickers:[]};
    P.pickers.forEach(function(p){p.figures.concat([p.port]).forEach(function(port){var i=figImg(p.node,port);if(i){i.parentNode.classList.add('pick');i.dataset.pick=p.id;i.title='click a part to change its painting order';}});});
  }
  function wrap(v,t){var span=t.max-t.min;v=t.min+((v-t.min)%span+span)%span;return Math.round(v*10)/10;}
  var D=null,dragged=0;
  window.addEventListener('pointerdown',function(e){
    var el=e.target;if(!el.dataset||!el.dataset.turn)return;
    var t=null;(config().turns||[]).forEach(function(x){if(x.node+'.'+x.param===el.dataset.turn)t=x;});
    if(!t||t.value===null)return;
    e.preventDefault();try{el.setPointerCapture(e.pointerId);}catch(_){}
    var lab=document.createElement('span');lab.className='turn-label';el.parentNode.appendChild(lab);
    D={t:t,el:el,x:e.clientX,w:el.getBoundingClientRect().width||1,v:t.value,lab:lab};lab.textContent=t.param+' '+t.value+'°';
  },true);
  window.addEventListener('pointermove',function(e){
    if(!D)return;D.v=wrap(D.t.value+(e.clientX-D.x)/D.w*D.t.per_width,D.t);D.lab.textContent=D.t.param+' '+D.v+(D.t.unit==='degrees'?'°':' '+D.t.unit);
  },true);
  function release(e){
    if(!D)return;var d=D;D=null;d.lab.remove();
    if(Math.abs(e.clientX-d.x)<3)return;
    dragged=Date.now();param(d.t.node,d.t.param,d.v);
  }
  window.addEventListener('pointerup',release,true);window.addEventListener('pointercancel',release,true);
  function closeMenu(){var m=$('part-menu');if(m)m.remove();}
  function partAt(p,el,e){
    var r=el.getBoundingClientRect(),x=Math.floor((e.clientX-r.left)*p.width/r.width/p.cell),y=Math.floor((e.clientY-r.top)*p.height/r.height/p.cell);
    var row=p.rows[y];if(!row)return null;
    for(var k=0,c=0;k<row.length;k+=2){c+=row[k+1];if(x<c)return row[k]<0?null:p.parts[row[k]];}
    return null;
  }
  function partEdit(l,part,what){
    if(!token){status('read only: open the address with #token=… to edit',true);return;}
    closeMenu();status('changing '+l.node+'.'+l.param+' …');
    post('/edit/parts',JSON.stringify({node:l.node,param:l.param,part:part,'do':what}),'application/json').then(function(j){
      status(j.ok?'set '+l.node+'.'+l.param+' = '+(j.value===null?'(default)':j.value):'not set: '+j.error,!j.ok);
    });
  }
  function menu(p,part,e){
    closeMenu();var m=document.createElement('div');m.id='part-menu';m.dataset.part=part;
    var h=document.createElement('b');h.textContent=part;m.appendChild(h);
    (config().parts.lists||[]).forEach(function(l){
      if(l.picker!==p.id)return;
      function btn(text,what,act){var b=document.createElement('button');b.type='button';b.textContent=text;b.dataset['do']=act;b.onclick=function(){partEdit(l,part,what);};m.appendChild(b);}
      if(l.edit==='order'){btn('bring to front','front','front');btn('send to back','back','back');}
      else{var on=l.current.indexOf(part)>=0;btn((on?'no longer ':'')+l.action+' this part','toggle',l.action);}
    });
    m.style.left=e.clientX+'px';m.style.top=e.clientY+'px';document.body.appendChild(m);
  }
  window.addEventListener('click',function(e){
    var el=e.target;
    if(el.dataset&&el.dataset.turn){e.stopPropagation();e.preventDefault();return;}
    if(el.dataset&&el.dataset.pick){
      e.stopPropagation();e.preventDefault();
      var p=null;(config().parts.pickers||[]).forEach(function(x){if(x.id===el.dataset.pick)p=x;});
      var part=p&&partAt(p,el,e);if(part)menu(p,part,e);else{closeMenu();status('no part there');}
      return;
    }
    var m=$('part-menu');if(m&&!m.contains(el))closeMenu();
  },true);
  document.addEventListener('stylfab:page',function(){marks();});
  document.addEventListener('stylfab:page',refreshed);
  document.addEventListener('stylfab:events',function(e){
    // an output shown before its run ends: the overlay and the node's figure
    e.detail.addEventListener('output',function(m){
      var d=JSON.parse(m.data),name=d.node+'.'+d.port;
      document.querySelectorAll('img.overlay').forEach(function(i){if(i.dataset.overlay===name)i.src=d.src;});
      var f=document.querySelector('#node-'+CSS.escape(d.node)+' figure[data-port="'+CSS.escape(d.port)+'"] img.map');
      if(f)f.src=d.src;
    });
    e.detail.addEventListener('edited',function(m){
      var d=JSON.parse(m.data);if(d.tab===tab)return;
      if(d.what==='paint'&&E.t&&d.target===E.t.id){
        if(E.dirty||E.saving)status('another tab saved '+E.t.file+'; your next save replaces it (last write wins)',true);
        else load(E.t,'another tab saved '+E.t.file+': loaded');
      }else status('another tab changed '+d.target);
    });
  });
  setup();refreshed();marks();
})();
"#;
